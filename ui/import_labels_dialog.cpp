#include "ui/import_labels_dialog.h"

#include <QComboBox>
#include <QDialogButtonBox>
#include <QFileDialog>
#include <QFileInfo>
#include <QFormLayout>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QPushButton>
#include <QSpinBox>
#include <QStackedWidget>
#include <QVBoxLayout>

#include <algorithm>
#include <map>

#include "core/util/error.h"

namespace reef::ui {

namespace {

QWidget* withBrowse(QLineEdit* edit, QWidget* parent, bool directory, const QString& title, const QString& filter = {}) {
  auto* row = new QWidget(parent);
  auto* h = new QHBoxLayout(row);
  h->setContentsMargins(0, 0, 0, 0);
  h->addWidget(edit, 1);
  auto* b = new QPushButton(QObject::tr("Browse..."), row);
  h->addWidget(b);
  QObject::connect(b, &QPushButton::clicked, row, [=] {
    const QString p = directory ? QFileDialog::getExistingDirectory(parent, title, edit->text())
                                : QFileDialog::getOpenFileName(parent, title, edit->text(), filter);
    if (!p.isEmpty()) edit->setText(p);
  });
  return row;
}

}  // namespace

ImportLabelsDialog::ImportLabelsDialog(QWidget* parent) : QDialog(parent) {
  setWindowTitle(tr("Import labelled patches"));
  auto* v = new QVBoxLayout(this);
  auto* intro = new QLabel(tr("Labels you already have become labelled patches of the project: their classes are "
                              "created (or reused by name) and the workbench shows them, one reviewed cluster per "
                              "class, beside your clusters. <b>Train... in weak mode</b> then learns from them."),
                           this);
  intro->setWordWrap(true);
  v->addWidget(intro);
  auto* top = new QFormLayout;
  m_kind = new QComboBox(this);
  m_kind->addItem(tr("ImageFolder: DIR/<class>/<image>"));
  m_kind->addItem(tr("CoralNet annotation export (CSV) and its images"));
  m_kind->addItem(tr("VIAME CSV tracks (DIVE) on a video or image folder"));
  m_kind->addItem(tr("BIIGLE annotation CSV report on a video or image folder"));
  top->addRow(tr("Labels:"), m_kind);
  v->addLayout(top);

  m_pages = new QStackedWidget(this);
  auto* folderPage = new QWidget(m_pages);
  auto* f1 = new QFormLayout(folderPage);
  m_folder = new QLineEdit(folderPage);
  f1->addRow(tr("Folder:"), withBrowse(m_folder, this, true, tr("ImageFolder of labelled patches")));
  m_groupBy = new QLineEdit(folderPage);
  m_groupBy->setPlaceholderText(tr("optional, e.g. ^[^/]+/([^_]+)_ for <class>/<quadrat>_<n>.jpg"));
  m_groupBy->setToolTip(tr("A regular expression searched in each image's path below the folder (capture group 1, "
                           "else the whole match): patches of one group, e.g. one quadrat image, stay together on "
                           "one side of the training split. Empty: every image is its own group."));
  f1->addRow(tr("Group by:"), m_groupBy);
  m_pages->addWidget(folderPage);

  auto* coralPage = new QWidget(m_pages);
  auto* f2 = new QFormLayout(coralPage);
  m_csv = new QLineEdit(coralPage);
  f2->addRow(tr("Annotations:"), withBrowse(m_csv, this, false, tr("CoralNet annotations"), tr("CSV files (*.csv);;All files (*)")));
  m_images = new QLineEdit(coralPage);
  f2->addRow(tr("Images folder:"), withBrowse(m_images, this, true, tr("Folder of the annotated images")));
  m_patchSize = new QSpinBox(coralPage);
  m_patchSize->setRange(32, 1024);
  m_patchSize->setValue(128);
  m_patchSize->setSuffix(tr(" px"));
  f2->addRow(tr("Patch size:"), m_patchSize);
  m_border = new QComboBox(coralPage);
  m_border->addItem(tr("skip points near the border"), QStringLiteral("skip"));
  m_border->addItem(tr("pad the image (reflect)"), QStringLiteral("pad"));
  f2->addRow(tr("Border:"), m_border);
  auto* note = new QLabel(tr("Columns Name, Row (pixel y), Column (pixel x) and Label or Label code; others are "
                             "ignored."),
                          coralPage);
  note->setWordWrap(true);
  f2->addRow(note);
  m_pages->addWidget(coralPage);

  // VIAME and BIIGLE share one page: the annotation file and the media it is on.
  auto* trackPage = new QWidget(m_pages);
  auto* f3 = new QFormLayout(trackPage);
  m_trackCsv = new QLineEdit(trackPage);
  f3->addRow(tr("Annotations:"), withBrowse(m_trackCsv, this, false, tr("VIAME or BIIGLE CSV"), tr("CSV files (*.csv);;All files (*)")));
  m_media = new QLineEdit(trackPage);
  auto* mediaRow = new QWidget(trackPage);
  auto* mh = new QHBoxLayout(mediaRow);
  mh->setContentsMargins(0, 0, 0, 0);
  mh->addWidget(m_media, 1);
  auto* videoButton = new QPushButton(tr("Video..."), mediaRow);
  auto* folderButton = new QPushButton(tr("Folder..."), mediaRow);
  mh->addWidget(videoButton);
  mh->addWidget(folderButton);
  connect(videoButton, &QPushButton::clicked, this, [this] {
    const QString p = QFileDialog::getOpenFileName(this, tr("The annotated video"), m_media->text(),
                                                   tr("Videos (*.mp4 *.avi *.mov *.mkv *.m4v);;All files (*)"));
    if (!p.isEmpty()) m_media->setText(p);
  });
  connect(folderButton, &QPushButton::clicked, this, [this] {
    const QString p = QFileDialog::getExistingDirectory(this, tr("The folder of the annotated images"), m_media->text());
    if (!p.isEmpty()) m_media->setText(p);
  });
  f3->addRow(tr("Video or images:"), mediaRow);
  auto* trackNote = new QLabel(tr("Every track (VIAME) or annotation (BIIGLE) becomes one labelled sequence of its "
                                  "boxes, cut from the frames; its class is its best-scoring species or its label."),
                               trackPage);
  trackNote->setWordWrap(true);
  f3->addRow(trackNote);
  m_pages->addWidget(trackPage);
  v->addWidget(m_pages);

  auto* bottom = new QFormLayout;
  m_encoding = new QComboBox(this);
  m_encoding->addItem(tr("JPEG (quality 95)"), QStringLiteral("jpg"));
  m_encoding->addItem(tr("PNG (lossless)"), QStringLiteral("png"));
  bottom->addRow(tr("Store patches as:"), m_encoding);
  v->addLayout(bottom);
  m_problem = new QLabel(this);
  m_problem->setWordWrap(true);
  m_problem->setStyleSheet(QStringLiteral("color: #b00020"));
  v->addWidget(m_problem);
  m_buttons = new QDialogButtonBox(QDialogButtonBox::Ok | QDialogButtonBox::Cancel, this);
  m_buttons->button(QDialogButtonBox::Ok)->setText(tr("Import"));
  v->addWidget(m_buttons);
  connect(m_buttons, &QDialogButtonBox::accepted, this, &QDialog::accept);
  connect(m_buttons, &QDialogButtonBox::rejected, this, &QDialog::reject);
  connect(m_kind, QOverload<int>::of(&QComboBox::currentIndexChanged), this, [this](int i) {
    m_pages->setCurrentIndex(std::min(i, 2));
    updateState();
  });
  for (QLineEdit* e : {m_folder, m_groupBy, m_csv, m_images, m_trackCsv, m_media}) connect(e, &QLineEdit::textChanged, this, [this] { updateState(); });
  updateState();
}

LabelImportOptions ImportLabelsDialog::options() const {
  LabelImportOptions o;
  if (m_kind->currentIndex() == 0) {
    o.imageFolder = m_folder->text().trimmed().toStdString();
    o.groupBy = m_groupBy->text().toStdString();
  } else if (m_kind->currentIndex() >= 2) {
    (m_kind->currentIndex() == 2 ? o.viame : o.biigle) = m_trackCsv->text().trimmed().toStdString();
    o.media = m_media->text().trimmed().toStdString();
  } else {
    o.coralnet = m_csv->text().trimmed().toStdString();
    o.images = m_images->text().trimmed().toStdString();
    o.patchSize = m_patchSize->value();
    o.border = m_border->currentData().toString().toStdString();
  }
  o.encoding = m_encoding->currentData().toString().toStdString();
  return o;
}

void ImportLabelsDialog::setImageFolder(const QString& dir, const QString& groupBy) {
  m_kind->setCurrentIndex(0);
  m_folder->setText(dir);
  m_groupBy->setText(groupBy);
}

void ImportLabelsDialog::setCoralNet(const QString& csv, const QString& images, int patchSize, bool pad) {
  m_kind->setCurrentIndex(1);
  m_csv->setText(csv);
  m_images->setText(images);
  m_patchSize->setValue(patchSize);
  m_border->setCurrentIndex(pad ? 1 : 0);
}

void ImportLabelsDialog::setTracks(bool biigle, const QString& csv, const QString& media) {
  m_kind->setCurrentIndex(biigle ? 3 : 2);
  m_trackCsv->setText(csv);
  m_media->setText(media);
}

void ImportLabelsDialog::setOptions(const LabelImportOptions& o) {
  const QString media = QString::fromStdString(o.media);
  if (!o.imageFolder.empty()) setImageFolder(QString::fromStdString(o.imageFolder), QString::fromStdString(o.groupBy));
  if (!o.coralnet.empty())
    setCoralNet(QString::fromStdString(o.coralnet), QString::fromStdString(o.images), o.patchSize, o.border == "pad");
  if (!o.viame.empty()) setTracks(false, QString::fromStdString(o.viame), media);
  if (!o.biigle.empty()) setTracks(true, QString::fromStdString(o.biigle), media);
  const int encoding = m_encoding->findData(QString::fromStdString(o.encoding));
  if (encoding >= 0) m_encoding->setCurrentIndex(encoding);
}

QString ImportLabelsDialog::problem() const {
  const LabelImportOptions o = options();
  if (m_kind->currentIndex() >= 2 && m_trackCsv->text().trimmed().isEmpty())
    return m_kind->currentIndex() == 2 ? tr("Choose the VIAME CSV.") : tr("Choose the BIIGLE CSV report.");
  if (m_kind->currentIndex() >= 2 && o.media.empty()) return tr("Choose the video or image folder the annotations are on.");
  if (o.imageFolder.empty() && o.coralnet.empty() && m_kind->currentIndex() < 2)
    return m_kind->currentIndex() == 0 ? tr("Choose the ImageFolder.") : tr("Choose the CoralNet CSV.");
  if (!o.coralnet.empty() && o.images.empty()) return tr("Choose the folder of the annotated images.");
  // Said as the path is typed, before Import is offered (the job would refuse it after the dialog closed).
  auto missing = [](const std::string& path, bool folder) {
    const QFileInfo f(QString::fromStdString(path));
    return !path.empty() && (folder ? !f.isDir() : !f.exists());
  };
  for (const auto& [path, folder] : {std::pair<const std::string&, bool>{o.imageFolder, true}, {o.images, true}})
    if (missing(path, folder)) return tr("%1: no such folder.").arg(QString::fromStdString(path));
  for (const std::string* path : {&o.coralnet, &o.viame, &o.biigle, &o.media})
    if (missing(*path, false)) return tr("%1: no such file or folder.").arg(QString::fromStdString(*path));
  try {
    o.check();
  } catch (const OptionError& e) {
    // The core names the fields by their keys; the form names them by its labels.
    static const std::map<std::string, const char*> labels = {
        {"imagefolder", QT_TR_NOOP("the ImageFolder")},      {"group_by", QT_TR_NOOP("Group by")},
        {"coralnet", QT_TR_NOOP("the CoralNet annotations")}, {"images", QT_TR_NOOP("Images folder")},
        {"viame", QT_TR_NOOP("the VIAME CSV")},               {"biigle", QT_TR_NOOP("the BIIGLE CSV report")},
        {"media", QT_TR_NOOP("Video or images")},             {"patch_size", QT_TR_NOOP("Patch size")},
        {"border", QT_TR_NOOP("Border")},                     {"encoding", QT_TR_NOOP("Encoding")}};
    const std::string m = e.worded([](const std::string& key) {
      const auto it = labels.find(key);
      return it == labels.end() ? key : tr(it->second).toStdString();
    });
    QString q = QString::fromStdString(m);
    if (!q.isEmpty()) q[0] = q[0].toUpper();
    return q;
  } catch (const Error& e) {
    return QString::fromStdString(e.what());
  }
  return {};
}

void ImportLabelsDialog::updateState() {
  const QString p = problem();
  m_problem->setText(p);
  m_buttons->button(QDialogButtonBox::Ok)->setEnabled(p.isEmpty());
}

}  // namespace reef::ui
