# Icons and the desktop entry. The .qrc is compiled into the GUI (Qt5::Core's rcc).
if(REEF_BUILD_GUI)
  qt5_add_resources(REEF_RESOURCE_SOURCES resources.qrc)
  add_library(reef_resources STATIC ${REEF_RESOURCE_SOURCES})
  target_link_libraries(reef_resources PUBLIC Qt5::Core)
endif()
install(FILES reefsearch-studio.desktop DESTINATION share/applications)
install(FILES reefsearch.png DESTINATION share/icons/hicolor/128x128/apps)
install(FILES reefsearch.svg DESTINATION share/icons/hicolor/scalable/apps RENAME reefsearch.svg)
