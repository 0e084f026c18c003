#pragma once
// File > Import labelled patches...: the options of core/project/label_import.h (an ImageFolder,
// a CoralNet annotation export with its images, or a VIAME / BIIGLE CSV with its video or images). The dialog only collects and checks the
// options (LabelImportOptions::check, the core's own message); MainWindow runs the import as a job.

#include <QDialog>

#include "core/project/label_import.h"

class QComboBox;
class QLabel;
class QLineEdit;
class QSpinBox;
class QStackedWidget;
class QDialogButtonBox;

namespace reef::ui {

class ImportLabelsDialog : public QDialog {
  Q_OBJECT
 public:
  explicit ImportLabelsDialog(QWidget* parent = nullptr);
  LabelImportOptions options() const;
  // For tests: fill the fields as a person would.
  void setImageFolder(const QString& dir, const QString& groupBy = QString());
  void setCoralNet(const QString& csv, const QString& images, int patchSize = 128, bool pad = false);
  void setTracks(bool biigle, const QString& csv, const QString& media);  // VIAME (false) or BIIGLE
  QString problem() const;  // the core's message for the current fields, empty when they are fine
  // The fields of an earlier import (the main window reopens the dialog with the last one, so a
  // refused import can be corrected rather than typed again).
  void setOptions(const LabelImportOptions& o);

 private:
  void updateState();
  QComboBox* m_kind = nullptr;
  QStackedWidget* m_pages = nullptr;
  QLineEdit *m_folder = nullptr, *m_groupBy = nullptr, *m_csv = nullptr, *m_images = nullptr, *m_trackCsv = nullptr,
            *m_media = nullptr;
  QSpinBox* m_patchSize = nullptr;
  QComboBox* m_border = nullptr;
  QComboBox* m_encoding = nullptr;
  QLabel* m_problem = nullptr;
  QDialogButtonBox* m_buttons = nullptr;
};

}  // namespace reef::ui
