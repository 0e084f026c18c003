# CPack: `ninja -C build package` writes reefsearch_<version>_amd64.deb with both programs, the
# desktop entry and the icon.
set(CPACK_GENERATOR "DEB")
set(CPACK_PACKAGE_NAME "reefsearch")
set(CPACK_PACKAGE_VERSION "${PROJECT_VERSION}")
set(CPACK_PACKAGE_CONTACT "ReefSearch developers <reefsearch@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Visual similarity search for underwater robots, from unlabelled reef video")
set(CPACK_DEBIAN_PACKAGE_SECTION "science")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_PACKAGING_INSTALL_PREFIX "/usr")
include(CPack)
