#include "ui/train_dialog.h"

#include "ui/project_session.h"

#include "core/embed/descriptor.h"
#include "core/util/fileio.h"

#include <QApplication>
#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFileDialog>
#include <QFormLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QPainter>
#include <QPainterPath>
#include <QPlainTextEdit>
#include <QProgressBar>
#include <QPushButton>
#include <QSpinBox>
#include <QTextBrowser>
#include <QStandardItemModel>
#include <QVBoxLayout>

#include <algorithm>
#include <cmath>
#include <map>

#include "core/project/embed_service.h"
#include "core/project/model_service.h"
#include "core/project/project.h"
#include "core/project/queries.h"
#include "core/train/fewshot.h"
#include "core/project/train_service.h"
#include "core/train/train_data.h"
#include "core/train/triplet_net.h"
#include "core/util/error.h"
#include "core/util/job.h"
#include "ui/compute_settings.h"
#include "ui/job_runner.h"

namespace reef::ui {

namespace {

// "128,64" <-> {128, 64}. False where a part is not a whole number (an empty text parses to no
// widths, which the options' own check refuses by count).
bool parseHeadWidths(const QString& text, std::vector<int>* out) {
  std::vector<int> widths;
  for (const QString& part : text.split(QLatin1Char(','), Qt::SkipEmptyParts)) {
    bool ok = false;
    const int v = part.trimmed().toInt(&ok);
    if (!ok) return false;
    widths.push_back(v);
  }
  if (out) *out = std::move(widths);
  return true;
}

QString headWidthsText(const std::vector<int>& widths) {
  QStringList parts;
  for (int v : widths) parts << QString::number(v);
  return parts.join(QLatin1Char(','));
}

// Starting-point kinds of the "Start from" box (item data).
const char* kStartDefault = "default";
const char* kStartRandom = "random";
const char* kStartFile = "file";
const char* kStartModel = "model";
constexpr int kKindRole = Qt::UserRole;
constexpr int kValueRole = Qt::UserRole + 1;
constexpr int kBackendRole = Qt::UserRole + 2;
constexpr int kTrainedRole = Qt::UserRole + 3;  // a model of the project that training made

}  // namespace

TrainDialog::TrainDialog(JobRunner* runner, ProjectSession* session, QWidget* parent)
    : QDialog(parent), m_runner(runner), m_session(session), m_projectPath(session->path()) {
  setObjectName(QStringLiteral("trainDialog"));
  setWindowTitle(tr("Train a descriptor (triplet fine-tuning)"));
  buildUi();
  connect(m_runner, &JobRunner::progress, this, &TrainDialog::onProgress);
  connect(m_runner, &JobRunner::noted, this, &TrainDialog::onNote);
  connect(m_runner, &JobRunner::eventOccurred, this, &TrainDialog::onEvent);
  connect(m_runner, &JobRunner::finished, this, &TrainDialog::onFinished);
  connect(m_runner, &JobRunner::started, this, [this] { updateButtons(); });
  reload();
  updateButtons();
}

TrainDialog::~TrainDialog() = default;

Project& TrainDialog::project() const {
  Project* p = m_session->project();
  REEF_CHECK(p && m_session->path() == m_projectPath, m_projectPath.toStdString(),
             ": the project this dialog was opened on is no longer open");
  return *p;
}

void TrainDialog::buildUi() {
  const TrainOptions d;
  auto* settings = new QVBoxLayout;

  auto* dataBox = new QGroupBox(tr("Data"), this);
  auto* dataForm = new QFormLayout(dataBox);
  m_mode = new QComboBox(dataBox);
  m_mode->setObjectName(QStringLiteral("mode"));
  m_mode->addItem(tr("weak: your classes (anchor and positive from one class)"), QStringLiteral("weak"));
  m_mode->addItem(tr("clusters: the automatic over-clusters, before any merge"), QStringLiteral("clusters"));
  m_mode->addItem(tr("sequences: tracked sequences (uncurated)"), QStringLiteral("sequences"));
  dataForm->addRow(tr("Mode:"), m_mode);
  m_dataLabel = new QLabel(tr("Checked when you start: the split keeps the last sequences of every source (of "
                              "imported labels: whole images or groups) for validation."), dataBox);
  m_dataLabel->setWordWrap(true);
  dataForm->addRow(m_dataLabel);
  settings->addWidget(dataBox);

  auto* netBox = new QGroupBox(tr("Network"), this);
  auto* netForm = new QFormLayout(netBox);
  m_trainable = new QComboBox(netBox);
  m_trainable->setObjectName(QStringLiteral("trainable"));
  m_trainable->addItem(tr("last: ResNet18 layer3 + layer4"), QStringLiteral("last"));
  m_trainable->addItem(tr("all: the whole ResNet18 trunk"), QStringLiteral("all"));
  m_trainable->addItem(tr("head: the classic descriptor's per-cell head (standardised MLP)"), QStringLiteral("head"));
  // Without ImageNet weights the classic head is what learns (core/train/README.md).
  if (!pathExists(defaultWeightsPath())) m_trainable->setCurrentIndex(m_trainable->findData(QStringLiteral("head")));
  netForm->addRow(tr("Trainable:"), m_trainable);
  m_backend = new QLabel(netBox);
  netForm->addRow(tr("Backend:"), m_backend);
  m_start = new QComboBox(netBox);
  m_start->setObjectName(QStringLiteral("start"));
  netForm->addRow(tr("Start from:"), m_start);
  auto* fileRow = new QHBoxLayout;
  m_weightsPath = new QLineEdit(netBox);
  m_weightsPath->setPlaceholderText(tr("ResNet18 .pth or .safetensors"));
  m_browse = new QPushButton(tr("Browse..."), netBox);
  fileRow->addWidget(m_weightsPath, 1);
  fileRow->addWidget(m_browse);
  netForm->addRow(tr("Weights file:"), fileRow);
  // A new classic head's layers and start (TrainOptions' head_widths and head_init, as the CLI's
  // --head-widths and --head-init); a start that is a trained head keeps its own layers.
  const auto& headTable = TrainOptions::table();
  m_headWidths = new QLineEdit(headWidthsText(d.headWidths), netBox);
  m_headWidths->setObjectName(QStringLiteral("headWidths"));
  m_headWidths->setToolTip(tr("%1, comma-separated, e.g. 128,64; for a new head")
                               .arg(QString::fromStdString(headTable.at("head_widths").help)));
  m_headInit = new QComboBox(netBox);
  m_headInit->setObjectName(QStringLiteral("headInit"));
  m_headInit->addItem(tr("auto: the identity where the widths allow it"), QStringLiteral("auto"));
  m_headInit->addItem(tr("identity: about the standardised classic descriptor"), QStringLiteral("identity"));
  m_headInit->addItem(tr("random: PyTorch's default initialisation"), QStringLiteral("random"));
  m_headInit->setCurrentIndex(std::max(0, m_headInit->findData(QString::fromStdString(d.headInit))));
  m_headInit->setToolTip(QString::fromStdString(headTable.at("head_init").help));
  m_centreSigma = new QDoubleSpinBox(netBox);
  m_centreSigma->setObjectName(QStringLiteral("centreSigma"));
  m_centreSigma->setRange(0.0, kMaxCentreSigma);
  m_centreSigma->setDecimals(3);
  m_centreSigma->setSingleStep(0.025);
  m_centreSigma->setSpecialValueText(tr("off"));
  m_centreSigma->setValue(d.centreSigma);
  m_centreSigma->setToolTip(tr("%1; for a new head").arg(QString::fromStdString(headTable.at("centre_sigma").help)));
  auto* headRow = new QHBoxLayout;
  headRow->addWidget(m_headWidths, 1);
  headRow->addWidget(new QLabel(tr("Head start:"), netBox));
  headRow->addWidget(m_headInit, 2);
  netForm->addRow(tr("Head widths:"), headRow);
  // On its own row: beside the head's fields it widened the form and squeezed the result panel.
  auto* centreRow = new QHBoxLayout;
  centreRow->addWidget(m_centreSigma);
  centreRow->addWidget(new QLabel(tr("of a patch's side: its centre cells count most (off: all alike)"), netBox), 1);
  netForm->addRow(tr("Centre σ:"), centreRow);
  settings->addWidget(netBox);

  auto* runBox = new QGroupBox(tr("Run"), this);
  auto* runForm = new QFormLayout(runBox);
  // Ranges, defaults and tooltips from TrainOptions' table (core/util/options.h): bound once there.
  const auto& table = TrainOptions::table();
  auto spin = [&](const char* key, const char* name) {
    const auto& f = table.at(key);
    auto* s = new QSpinBox(runBox);
    s->setRange(static_cast<int>(f.lo), static_cast<int>(std::min(f.hi, 2147483647.0)));
    s->setValue(static_cast<int>(f.get(d).asInt()));
    s->setToolTip(QString::fromStdString(f.help));
    s->setObjectName(QLatin1String(name));
    return s;
  };
  m_epochs = spin("epochs", "epochs");
  m_epochs->setSpecialValueText(tr("auto (head 20, resnet18 10)"));
  m_triplets = spin("triplets_per_epoch", "triplets");
  m_triplets->setSingleStep(100);
  m_batch = spin("batch", "batch");
  m_seed = spin("seed", "seed");
  m_patience = spin("patience", "patience");
  m_patience->setSpecialValueText(tr("auto (head 5, resnet18 3)"));
  m_size = spin("input_size", "size");
  m_size->setSingleStep(table.at("input_size").multipleOf);
  m_threads = spin("threads", "threads");
  m_threads->setSpecialValueText(tr("all cores"));
  auto pair = [&](QWidget* a, const QString& label, QWidget* b) {
    auto* row = new QHBoxLayout;
    row->addWidget(a, 1);
    row->addWidget(new QLabel(label, runBox));
    row->addWidget(b, 1);
    return row;
  };
  runForm->addRow(tr("Epochs:"), pair(m_epochs, tr("Patience:"), m_patience));
  runForm->addRow(tr("Triplets / epoch:"), pair(m_triplets, tr("Batch:"), m_batch));
  runForm->addRow(tr("Seed:"), pair(m_seed, tr("Threads:"), m_threads));
  m_lr = new QDoubleSpinBox(runBox);
  m_lr->setDecimals(6);
  m_lr->setRange(0.000001, 0.999999);
  m_lr->setSingleStep(0.0001);
  m_lr->setValue(d.lr);
  m_margin = new QDoubleSpinBox(runBox);
  m_margin->setDecimals(2);
  m_margin->setRange(0.01, 2.0);
  m_margin->setSingleStep(0.05);
  m_margin->setValue(d.margin);
  runForm->addRow(tr("Learning rate:"), pair(m_lr, tr("Margin:"), m_margin));
  m_valFraction = new QDoubleSpinBox(runBox);
  m_valFraction->setDecimals(2);
  m_valFraction->setRange(0.05, 0.95);
  m_valFraction->setSingleStep(0.05);
  m_valFraction->setValue(d.valFraction);
  runForm->addRow(tr("Validation share:"), pair(m_valFraction, tr("Patch size:"), m_size));
  m_name = new QLineEdit(runBox);
  m_name->setObjectName(QStringLiteral("modelName"));
  m_name->setPlaceholderText(tr("default: <mode>-<trainable>-run<id>"));
  runForm->addRow(tr("Model name:"), m_name);
  m_evalFolder = new QLineEdit(runBox);
  m_evalFolder->setObjectName(QStringLiteral("evalFolder"));
  m_evalFolder->setPlaceholderText(tr("optional: DIR/<class>/<image> for few-shot before / after"));
  runForm->addRow(tr("Eval folder:"), m_evalFolder);
  m_augment = new QCheckBox(tr("Augment (flips, rotation, blur; colour jitter for resnet18)"), runBox);
  m_augment->setTristate(true);
  m_augment->setCheckState(Qt::PartiallyChecked);  // what fits: off for the head, on for resnet18
  m_augment->setToolTip(tr("Partly checked: what fits the trainable part (off for the classic head, on for resnet18)"));
  m_reembed = new QCheckBox(tr("Afterwards re-embed every sequence and re-cluster"), runBox);
  m_reembed->setObjectName(QStringLiteral("reembed"));
  m_restart = new QCheckBox(tr("Start over (discard an unfinished run with these options)"), runBox);
  runForm->addRow(m_augment);
  runForm->addRow(m_reembed);
  runForm->addRow(m_restart);
  settings->addWidget(runBox);

  auto* resumeRow = new QHBoxLayout;
  m_unfinishedLabel = new QLabel(this);
  m_unfinishedLabel->setWordWrap(true);
  m_resumeButton = new QPushButton(tr("&Resume"), this);
  m_resumeButton->setObjectName(QStringLiteral("resume"));
  m_resumeButton->setToolTip(tr("Continue the newest unfinished run from its last checkpoint"));
  resumeRow->addWidget(m_unfinishedLabel, 1);
  resumeRow->addWidget(m_resumeButton);
  settings->addLayout(resumeRow);
  settings->addStretch(1);

  auto* results = new QVBoxLayout;
  m_progress = new QProgressBar(this);
  m_progress->setRange(0, 1);
  m_progress->setValue(0);
  m_status = new QLabel(tr("Set the options and press Train."), this);
  m_status->setObjectName(QStringLiteral("trainStatus"));
  m_status->setWordWrap(true);
  // A taken model name is said as it is typed (the whole check, which reads the training data,
  // runs when Train is pressed).
  connect(m_name, &QLineEdit::textChanged, this, [this](const QString& text) {
    if (m_running) return;
    const QString name = text.trimmed();
    bool taken = false;
    try {
      taken = !name.isEmpty() && m_session && m_session->isOpen() && findModel(project().db(), name.toStdString()) != 0;
    } catch (const std::exception&) {
      return;
    }
    if (taken)
      setStatus(tr("A model named '%1' exists already; choose another Model name.").arg(name), true);
    else if (m_nameTaken)
      setStatus(tr("Set the options and press Train."), false);
    m_nameTaken = taken;
  });
  m_status->setTextInteractionFlags(Qt::TextSelectableByMouse);
  m_curve = new TrainCurveView(this);
  m_result = new QTextBrowser(this);
  m_result->setObjectName(QStringLiteral("trainResult"));
  m_result->setFrameShape(QFrame::NoFrame);
  m_result->viewport()->setAutoFillBackground(false);  // reads as text of the dialog, not a field
  m_result->setMinimumHeight(m_result->fontMetrics().height() * 9 + 8);
  m_result->setHtml(tr("<i>The new model and its before / after figures appear here when the run ends.</i>"));
  m_log = new QPlainTextEdit(this);
  m_log->setReadOnly(true);
  m_log->setMaximumBlockCount(2000);
  m_log->setFixedHeight(m_log->fontMetrics().height() * 4 + 12);
  results->addWidget(m_progress);
  results->addWidget(m_status);
  results->addWidget(m_curve, 1);
  results->addWidget(m_result);
  results->addWidget(m_log);

  auto* columns = new QHBoxLayout;
  columns->addLayout(settings, 0);
  columns->addLayout(results, 1);
  auto* buttons = new QHBoxLayout;
  m_startButton = new QPushButton(tr("&Train"), this);
  m_startButton->setObjectName(QStringLiteral("train"));
  m_startButton->setDefault(true);
  m_cancelButton = new QPushButton(tr("&Cancel training"), this);
  m_cancelButton->setObjectName(QStringLiteral("cancelTraining"));
  m_closeButton = new QPushButton(tr("Close"), this);
  m_searchWithButton = new QPushButton(tr("&Search with this model"), this);
  m_searchWithButton->setObjectName(QStringLiteral("searchWithModel"));
  m_searchWithButton->setToolTip(tr("Use the model this run stored for the search shown in the Search preview tab "
                                    "(Edit > Undo there takes it back)"));
  buttons->addWidget(m_searchWithButton);
  buttons->addStretch(1);
  buttons->addWidget(m_startButton);
  buttons->addWidget(m_cancelButton);
  buttons->addWidget(m_closeButton);
  auto* layout = new QVBoxLayout(this);
  layout->addLayout(columns, 1);
  layout->addLayout(buttons);
  resize(1120, 720);

  connect(m_trainable, qOverload<int>(&QComboBox::currentIndexChanged), this, [this] { updateStartChoices(); });
  connect(m_start, qOverload<int>(&QComboBox::currentIndexChanged), this, [this] { updateStartChoices(); });
  connect(m_headInit, qOverload<int>(&QComboBox::currentIndexChanged), this, [this] { updateStartChoices(); });
  connect(m_headWidths, &QLineEdit::textChanged, this, [this] { updateStartChoices(); });
  connect(m_browse, &QPushButton::clicked, this, [this] {
    const QString f = QFileDialog::getOpenFileName(this, tr("ResNet18 weights"), QString(),
                                                   tr("Weights (*.pth *.safetensors)"));
    if (f.isEmpty()) return;
    m_weightsPath->setText(f);
    const int i = m_start->findData(QLatin1String(kStartFile), kKindRole);
    if (i >= 0) m_start->setCurrentIndex(i);
  });
  connect(m_startButton, &QPushButton::clicked, this, [this] { start(); });
  connect(m_cancelButton, &QPushButton::clicked, this, [this] { cancel(); });
  connect(m_resumeButton, &QPushButton::clicked, this, [this] { resumeUnfinished(); });
  connect(m_closeButton, &QPushButton::clicked, this, &QDialog::close);
  connect(m_searchWithButton, &QPushButton::clicked, this, [this] {
    if (!m_report) return;
    if (m_session->path() != m_projectPath)  // the window has another project open since
      return setStatus(tr("%1 is in %2, which is no longer the open project.")
                           .arg(QString::fromStdString(m_report->modelName), m_projectPath),
                       true);
    Q_EMIT searchWithModel(QString::fromStdString(m_report->modelName));
  });
}

void TrainDialog::reload() {
  const QString previousKind = m_start->currentData(kKindRole).toString();
  const QString previousValue = m_start->currentData(kValueRole).toString();
  QSignalBlocker block(m_start);
  m_start->clear();
  m_start->addItem(QString(), QLatin1String(kStartDefault));  // labelled by updateStartChoices
  m_start->addItem(tr("Random initialisation (from the seed)"), QLatin1String(kStartRandom));
  m_start->addItem(tr("A ResNet18 weights file"), QLatin1String(kStartFile));
  m_unfinished = 0;
  QString unfinished;
  try {
    Project* project = &this->project();  // the session's connection
    for (const ModelRow& m : listModels(*project)) {
      const QString name = QString::fromStdString(m.name);
      const QString backend = QString::fromStdString(m.backend);
      m_start->addItem(tr("Model %1 (%2%3)").arg(name, backend, m.trained ? tr(", trained") : QString()),
                       QLatin1String(kStartModel));
      const int i = m_start->count() - 1;
      m_start->setItemData(i, name, kValueRole);
      m_start->setItemData(i, backend, kBackendRole);
      m_start->setItemData(i, m.trained, kTrainedRole);
    }
    const std::vector<TrainRunRow> runs = unfinishedTrainRuns(*project);
    m_unfinished = static_cast<int>(runs.size());
    if (!runs.empty()) {
      const Json& o = runs.front().params["options"];
      unfinished = tr("Unfinished run %1: %2 mode, trainable %3, stopped after epoch %4 of %5.")
                       .arg(runs.front().id)
                       .arg(QString::fromStdString(o["mode"].asString()), QString::fromStdString(o["trainable"].asString()))
                       .arg(runs.front().epoch)
                       .arg(o["epochs"].asInt());
    }
    if (m_unfinished > 1) unfinished += tr(" (%1 unfinished runs in all; Resume continues the newest.)").arg(m_unfinished);
  } catch (const std::exception& e) {
    setStatus(QString::fromUtf8(e.what()), true);
  }
  m_unfinishedLabel->setText(unfinished);
  m_unfinishedLabel->setVisible(m_unfinished > 0);
  int keep = 0;
  for (int i = 0; i < m_start->count(); ++i)
    if (m_start->itemData(i, kKindRole).toString() == previousKind &&
        m_start->itemData(i, kValueRole).toString() == previousValue)
      keep = i;
  m_start->setCurrentIndex(keep);
  updateStartChoices();
  updateButtons();
}

void TrainDialog::updateStartChoices() {
  const bool head = m_trainable->currentData().toString() == QLatin1String("head");
  // What a new head starts as, resolved as the training code resolves auto.
  std::vector<int> widths;
  const bool identity = parseHeadWidths(m_headWidths->text(), &widths) &&
                        (m_headInit->currentData().toString() == QLatin1String("identity") ||
                         (m_headInit->currentData().toString() == QLatin1String("auto") && headCanStartAsIdentity(widths)));
  m_start->setItemText(0, !head      ? tr("Default: ImageNet weights if fetched, else random init")
                          : identity ? tr("Default: the classic descriptor (identity head)")
                                     : tr("Default: the classic descriptor (random head)"));
  // A start of the other backend is refused by the training code: offer only matching ones.
  auto* model = qobject_cast<QStandardItemModel*>(m_start->model());
  int firstEnabled = -1;
  for (int i = 0; i < m_start->count(); ++i) {
    const QString kind = m_start->itemData(i, kKindRole).toString();
    bool ok = true;
    if (kind == QLatin1String(kStartRandom) || kind == QLatin1String(kStartFile)) ok = !head;
    if (kind == QLatin1String(kStartModel))
      ok = (m_start->itemData(i, kBackendRole).toString() == QLatin1String("classic")) == head;
    if (model && model->item(i)) model->item(i)->setEnabled(ok);
    if (ok && firstEnabled < 0) firstEnabled = i;
  }
  if (model && model->item(m_start->currentIndex()) && !model->item(m_start->currentIndex())->isEnabled()) {
    QSignalBlocker block(m_start);
    m_start->setCurrentIndex(std::max(0, firstEnabled));
  }
  const bool file = m_start->currentData(kKindRole).toString() == QLatin1String(kStartFile);
  m_weightsPath->setEnabled(file && !m_running);
  m_browse->setEnabled(file && !m_running);
  // A trained head keeps its own layers: the new head's fields are off for it.
  const bool newHead = startsNewHead();
  m_backend->setText(!head      ? tr("resnet18 (conv5 descriptor)")
                     : !newHead ? tr("classic (colour and texture cells; the trained head continues)")
                     : identity ? tr("classic (colour and texture cells; a new head starts as the identity)")
                                : tr("classic (colour and texture cells; a new head starts from random weights)"));
  m_headWidths->setEnabled(newHead && !m_running);
  m_headInit->setEnabled(newHead && !m_running);
  m_centreSigma->setEnabled(newHead && !m_running);
}

bool TrainDialog::startsNewHead() const {
  if (m_trainable->currentData().toString() != QLatin1String("head")) return false;
  const QString kind = m_start->currentData(kKindRole).toString();
  return kind == QLatin1String(kStartDefault) ||
         (kind == QLatin1String(kStartModel) && !m_start->currentData(kTrainedRole).toBool());
}

TrainOptions TrainDialog::options() const {
  TrainOptions o;
  o.mode = m_mode->currentData().toString().toStdString();
  o.trainable = m_trainable->currentData().toString().toStdString();
  const QString kind = m_start->currentData(kKindRole).toString();
  if (kind == QLatin1String(kStartRandom)) o.weights = "random";
  else if (kind == QLatin1String(kStartFile)) o.weights = m_weightsPath->text().trimmed().toStdString();
  else if (kind == QLatin1String(kStartModel)) o.from = m_start->currentData(kValueRole).toString().toStdString();
  o.seed = static_cast<std::uint64_t>(m_seed->value());
  o.epochs = m_epochs->value();
  o.tripletsPerEpoch = m_triplets->value();
  o.batch = m_batch->value();
  o.lr = m_lr->value();
  o.margin = m_margin->value();
  o.valFraction = m_valFraction->value();
  o.patience = m_patience->value();
  o.inputSize = m_size->value();
  o.threads = m_threads->value();
  o.precision = precisionSetting();  // Tools > ResNet18 precision
  o.augment = m_augment->checkState() == Qt::PartiallyChecked ? -1 : m_augment->checkState() == Qt::Checked ? 1 : 0;
  o.restart = m_restart->isChecked();
  o.reembed = m_reembed->isChecked();
  o.evalFolder = m_evalFolder->text().trimmed().toStdString();
  o.name = m_name->text().trimmed().toStdString();
  if (startsNewHead()) {  // else the defaults: the fields are off and their text is not checked
    parseHeadWidths(m_headWidths->text(), &o.headWidths);  // check() refuses what does not parse
    o.headInit = m_headInit->currentData().toString().toStdString();
    o.centreSigma = m_centreSigma->value();
  }
  return o;
}

void TrainDialog::setOptions(const TrainOptions& o) {
  auto select = [](QComboBox* box, const std::string& value) {
    const int i = box->findData(QString::fromStdString(value));
    if (i >= 0) box->setCurrentIndex(i);
  };
  select(m_mode, o.mode);
  select(m_trainable, o.trainable);
  int start = 0;
  for (int i = 0; i < m_start->count(); ++i) {
    const QString kind = m_start->itemData(i, kKindRole).toString();
    if (!o.from.empty() && kind == QLatin1String(kStartModel) &&
        m_start->itemData(i, kValueRole).toString() == QString::fromStdString(o.from))
      start = i;
    if (o.from.empty() && o.weights == "random" && kind == QLatin1String(kStartRandom)) start = i;
    if (o.from.empty() && !o.weights.empty() && o.weights != "random" && kind == QLatin1String(kStartFile)) start = i;
  }
  m_start->setCurrentIndex(start);
  if (!o.weights.empty() && o.weights != "random") m_weightsPath->setText(QString::fromStdString(o.weights));
  m_seed->setValue(static_cast<int>(o.seed));
  m_epochs->setValue(o.epochs);
  m_triplets->setValue(o.tripletsPerEpoch);
  m_batch->setValue(o.batch);
  m_lr->setValue(o.lr);
  m_margin->setValue(o.margin);
  m_valFraction->setValue(o.valFraction);
  m_patience->setValue(o.patience);
  m_size->setValue(o.inputSize);
  m_threads->setValue(o.threads);
  m_augment->setCheckState(o.augment < 0 ? Qt::PartiallyChecked : o.augment ? Qt::Checked : Qt::Unchecked);
  m_restart->setChecked(o.restart);
  m_reembed->setChecked(o.reembed);
  m_evalFolder->setText(QString::fromStdString(o.evalFolder));
  m_name->setText(QString::fromStdString(o.name));
  m_headWidths->setText(headWidthsText(o.headWidths));
  select(m_headInit, o.headInit);
  m_centreSigma->setValue(o.centreSigma);
  updateStartChoices();
}

QString TrainDialog::validate() { return check(options()); }

QString TrainDialog::check(const TrainOptions& o) {
  // Reading the data (loadTrainData reads every patch that takes part) takes a moment on a large project.
  QApplication::setOverrideCursor(Qt::WaitCursor);
  struct Restore {
    ~Restore() { QApplication::restoreOverrideCursor(); }
  } restore;
  try {
    if (m_start->currentData(kKindRole).toString() == QLatin1String(kStartFile) && o.weights.empty())
      throw Error("choose the ResNet18 weights file to start from (or another starting point)");
    if (startsNewHead() && !parseHeadWidths(m_headWidths->text(), nullptr))
      throw OptionError("head_widths", "head_widths must be whole numbers separated by commas, such as 128,64; got '" +
                                           m_headWidths->text().trimmed().toStdString() + "'");
    o.check();
    Project* project = &this->project();  // the session's connection
    Database& db = project->db();
    // What trainModel refuses before any work: LibTorch missing, bad options, the start, a taken
    // name, another process training the project.
    preflightTraining(*project, o);
    if (!o.evalFolder.empty()) listImageFolder(o.evalFolder, o.evalPerClass);
    // The training code's own data checks (no clustering, no classes, one class, too few sequences
    // for the split): what trainModel refuses before any work.
    const TrainData data = loadTrainData(db, o.mode, o.valFraction);
    const Json s = data.summary();
    const QString unit = o.mode == "weak" ? tr("classes") : o.mode == "clusters" ? tr("clusters") : tr("sequences");
    m_dataLabel->setText(tr("%1 %2 train, %3 validate; %4 training and %5 validation sequences (%6 dropped at "
                            "the split), %7 patches.")
                             .arg(s["train_groups"].asInt())
                             .arg(unit)
                             .arg(s["val_groups"].asInt())
                             .arg(s["train_sequences"].asInt())
                             .arg(s["val_sequences"].asInt())
                             .arg(s["dropped_at_split"].asInt())
                             .arg(s["patches"].asInt()));
  } catch (const OptionError& e) {
    // The core names the field; the form names it by its label.
    const QString message =
        e.isRelation() ? QString::fromStdString(e.worded([](const std::string& k) { return fieldLabel(k).toStdString(); }))
                       : QStringLiteral("%1: %2").arg(fieldLabel(e.field()), QString::fromStdString(e.rest()));
    setStatus(message, true);
    return message;
  } catch (const std::exception& e) {
    const QString message = QString::fromUtf8(e.what());
    setStatus(message, true);
    return message;
  }
  return QString();
}

QString TrainDialog::fieldLabel(const std::string& key) {
  static const std::map<std::string, const char*> labels = {
      {"mode", QT_TR_NOOP("Mode")},
      {"trainable", QT_TR_NOOP("Trainable")},
      {"from", QT_TR_NOOP("Start from")},
      {"weights", QT_TR_NOOP("Weights file")},
      {"seed", QT_TR_NOOP("Seed")},
      {"epochs", QT_TR_NOOP("Epochs")},
      {"triplets_per_epoch", QT_TR_NOOP("Triplets / epoch")},
      {"batch", QT_TR_NOOP("Batch")},
      {"lr", QT_TR_NOOP("Learning rate")},
      {"margin", QT_TR_NOOP("Margin")},
      {"val_fraction", QT_TR_NOOP("Validation share")},
      {"patience", QT_TR_NOOP("Patience")},
      {"input_size", QT_TR_NOOP("Patch size")},
      {"threads", QT_TR_NOOP("Threads")},
      {"augment", QT_TR_NOOP("Augment")},
      {"head_widths", QT_TR_NOOP("Head widths")},
      {"head_init", QT_TR_NOOP("Head start")},
      {"centre_sigma", QT_TR_NOOP("Centre σ")},
      {"eval_folder", QT_TR_NOOP("Eval folder")},
      {"name", QT_TR_NOOP("Model name")},
      {"precision", QT_TR_NOOP("Tools > ResNet18 precision")},
  };
  auto it = labels.find(key);
  return it != labels.end() ? tr(it->second) : QString::fromStdString(key);
}

bool TrainDialog::start() { return startWith(options()); }

namespace {
// The epochs a run of `o` plans, as the run resolves them (0 = what fits the trainable part).
int plannedEpochs(const TrainOptions& o) { return o.trainable.empty() ? o.epochs : withTrainDefaults(o).epochs; }
}  // namespace

QString TrainDialog::jobTitle(const TrainOptions& o) {
  const int epochs = plannedEpochs(o);
  const QString mode = QString::fromStdString(o.mode), part = QString::fromStdString(o.trainable);
  return epochs > 0 ? tr("Training (%1 mode, %2, up to %3 epochs)").arg(mode, part).arg(epochs)
                    : tr("Training (%1 mode, %2)").arg(mode, part);
}

bool TrainDialog::startWith(const TrainOptions& o) {
  if (m_running || m_runner->isRunning()) {
    setStatus(tr("Another job is running; wait for it or cancel it first."), true);
    return false;
  }
  if (!check(o).isEmpty()) return false;
  const std::string path = m_projectPath.toStdString();
  auto pending = std::make_shared<TrainReport>();
  const bool started = m_runner->start(jobTitle(o), [path, o, pending](JobContext& ctx) {
    auto p = Project::open(path, OpenMode::ReadWrite);
    runRecordedJob(*p, "train", o.toJson(), [&] { *pending = trainModel(*p, o, ctx); });
  });
  if (!started) {
    setStatus(tr("Another job is running; wait for it or cancel it first."), true);
    return false;
  }
  m_pending = pending;
  m_report.reset();
  m_running = true;
  m_lastEpochSeen = 0;
  m_curve->clear();
  m_curve->setPlannedEpochs(plannedEpochs(o));
  m_result->setHtml(tr("<i>Training...</i>"));
  m_log->clear();
  m_progress->setRange(0, 0);
  setStatus(tr("Reading the data and the starting model..."));
  m_restart->setChecked(false);  // a later Train resumes this run unless asked again
  updateStartChoices();
  updateButtons();
  return true;
}

void TrainDialog::cancel() {
  if (!m_running) return;
  m_runner->cancel();
  setStatus(tr("Cancelling: the job stops at its next batch; the last checkpoint stays in the project."));
}

bool TrainDialog::resumeUnfinished() {
  if (m_running) return false;
  TrainOptions o = options();
  try {
    Project* project = &this->project();  // the session's connection
    const std::vector<TrainRunRow> runs = unfinishedTrainRuns(*project);
    if (runs.empty()) {
      setStatus(tr("The project has no unfinished training run."), true);
      return false;
    }
    const Json params = runs.front().params;
    // The options that identify the run (the stored record, read through TrainOptions' table); the
    // fields it does not store keep the form's values.
    o = TrainOptions::fromJson(params["options"], o);
    if (o.trainable != "head") {  // not a head run's: not the form's
      o.headInit = TrainOptions().headInit;
      o.centreSigma = TrainOptions().centreSigma;
    }
    o.restart = false;
    setOptions(o);  // shown; the exact values (beyond the boxes' precision) start the run
  } catch (const std::exception& e) {
    setStatus(QString::fromUtf8(e.what()), true);
    return false;
  }
  return startWith(o);
}

void TrainDialog::updateButtons() {
  const bool busy = m_runner->isRunning();
  m_startButton->setEnabled(!busy);
  m_cancelButton->setEnabled(m_running);
  m_searchWithButton->setEnabled(!m_running && m_report != nullptr);
  m_resumeButton->setVisible(m_unfinished > 0);
  m_resumeButton->setEnabled(!busy && m_unfinished > 0);
  for (QWidget* w : std::initializer_list<QWidget*>{m_mode, m_trainable, m_start, m_epochs, m_triplets, m_batch, m_seed,
                                                    m_patience, m_size, m_threads, m_lr, m_margin, m_valFraction,
                                                    m_augment, m_reembed, m_restart, m_name, m_evalFolder})
    w->setEnabled(!m_running);
  updateStartChoices();  // the start's, the weights file's and the head's fields: by the trainable part too
}

void TrainDialog::setStatus(const QString& text, bool error) {
  m_status->setStyleSheet(error ? QStringLiteral("color: #b00020;") : QString());
  m_status->setText(text);
}

QString TrainDialog::statusText() const { return m_status->text(); }

QString TrainDialog::resultText() const { return m_result->toPlainText(); }

}  // namespace reef::ui
