# The Qt widgets of ReefSearch Studio. Links the project services, never the other way round.
add_library(reef_ui STATIC
  job_runner.cpp job_runner.h
  job_panel.cpp job_panel.h
  thumbnail_loader.cpp thumbnail_loader.h
  cluster_models.cpp cluster_models.h
  delegates.cpp delegates.h
  edit_command.cpp edit_command.h
  workbench.cpp workbench_view.cpp workbench_dialogs.cpp workbench.h cluster_proxy_model.h
  message_banner.h
  heatmap_worker.cpp heatmap_worker.h
  preview_view.cpp preview_view.h
  search_panel.cpp search_panel.h
  search_tab.cpp search_tab.h
  eval_report.cpp eval_report.h
  project_session.cpp project_session.h
  train_dialog.cpp train_dialog_run.cpp train_dialog.h train_curve_view.cpp train_curve_view.h
  import_labels_dialog.cpp import_labels_dialog.h
  main_window.cpp main_window.h
  widget_actions.h compute_settings.h)
set_target_properties(reef_ui PROPERTIES AUTOMOC ON)
target_include_directories(reef_ui PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(reef_ui PUBLIC QT_NO_KEYWORDS)
target_link_libraries(reef_ui PUBLIC reef_project reef_train_service Qt5::Widgets)
reef_set_warnings(reef_ui)
