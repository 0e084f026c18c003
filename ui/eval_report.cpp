#include "ui/eval_report.h"

#include <QComboBox>
#include <QFileDialog>
#include <QFormLayout>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QLineEdit>
#include <QPainter>
#include <QPushButton>
#include <QScrollArea>
#include <QSpinBox>
#include <QTableWidget>
#include <QVBoxLayout>

#include <algorithm>

#include "core/eval/classify.h"
#include "core/project/eval_service.h"
#include "core/util/error.h"
#include "core/util/job.h"
#include "ui/job_runner.h"

namespace reef::ui {

namespace {

QString pm(const MeanStd& m) { return QStringLiteral("%1 ± %2").arg(m.mean, 0, 'f', 3).arg(m.std, 0, 'f', 3); }

}  // namespace

EvalReport::EvalReport(JobRunner* runner, QWidget* parent) : QWidget(parent), m_runner(runner) {
  setObjectName(QStringLiteral("evalReport"));
  m_folder = new QLineEdit(this);
  m_folder->setPlaceholderText(tr("ImageFolder: DIR/<class>/<image>"));
  auto* browse = new QPushButton(tr("Browse..."), this);
  connect(browse, &QPushButton::clicked, this, [this] {
    const QString d = QFileDialog::getExistingDirectory(this, tr("Labelled patches (ImageFolder)"), m_folder->text());
    if (!d.isEmpty()) m_folder->setText(d);
  });
  auto* folderRow = new QHBoxLayout;
  folderRow->addWidget(m_folder, 1);
  folderRow->addWidget(browse);
  m_backend = new QComboBox(this);
  m_backend->addItem(tr("classic (colour and texture)"), QStringLiteral("classic"));
  m_backend->addItem(tr("ResNet18, random initialisation"), QStringLiteral("resnet18"));
  m_shots = new QLineEdit(QStringLiteral("1,5,10"), this);
  m_repeats = new QSpinBox(this);
  m_repeats->setRange(1, 1000);
  m_repeats->setValue(10);
  m_group = new QLineEdit(this);
  m_group->setPlaceholderText(tr("optional regular expression: patches of one group never meet as exemplar and query"));
  m_run = new QPushButton(tr("&Evaluate"), this);
  m_status = new QLabel(tr("Choose a folder of labelled patches."), this);
  m_status->setWordWrap(true);
  auto* form = new QFormLayout;
  form->addRow(tr("Patches"), folderRow);
  form->addRow(tr("Descriptor"), m_backend);
  form->addRow(tr("Shots"), m_shots);
  form->addRow(tr("Repeats"), m_repeats);
  form->addRow(tr("Group by"), m_group);

  m_table = new QTableWidget(0, 8, this);
  m_table->setHorizontalHeaderLabels({tr("Model"), tr("Shots"), tr("Acc"), tr("P"), tr("R"), tr("F1"), tr("Macro F1"),
                                      tr("Queries")});
  m_table->setEditTriggers(QAbstractItemView::NoEditTriggers);
  m_table->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  m_table->verticalHeader()->hide();
  m_shotPicker = new QComboBox(this);
  connect(m_shotPicker, qOverload<int>(&QComboBox::currentIndexChanged), this, &EvalReport::showConfusion);
  m_picture = new QLabel(this);
  m_picture->setAlignment(Qt::AlignTop | Qt::AlignHCenter);
  auto* scroll = new QScrollArea(this);
  scroll->setWidget(m_picture);
  scroll->setWidgetResizable(true);

  auto* buttons = new QHBoxLayout;
  buttons->addWidget(m_run);
  buttons->addWidget(m_status, 1);
  auto* confusionRow = new QHBoxLayout;
  confusionRow->addWidget(new QLabel(tr("Confusion matrix (summed over the repeats) at"), this));
  confusionRow->addWidget(m_shotPicker);
  confusionRow->addStretch(1);
  auto* layout = new QVBoxLayout(this);
  layout->addLayout(form);
  layout->addLayout(buttons);
  layout->addWidget(m_table);
  layout->addLayout(confusionRow);
  layout->addWidget(scroll, 1);
  connect(m_run, &QPushButton::clicked, this, [this] { run(); });
}

EvalReport::~EvalReport() = default;

void EvalReport::setPatchFolder(const QString& dir) { m_folder->setText(dir); }
void EvalReport::setShots(const QString& list) { m_shots->setText(list); }
void EvalReport::setRepeats(int repeats) { m_repeats->setValue(repeats); }
void EvalReport::setGroupPattern(const QString& regex) { m_group->setText(regex); }
QString EvalReport::statusText() const { return m_status->text(); }

void EvalReport::setProjectPath(const QString& path) {
  m_projectPath = path;
  const int i = m_backend->findData(QStringLiteral("project"));
  if (i >= 0) m_backend->removeItem(i);
  if (!path.isEmpty())
    m_backend->addItem(tr("model of the project's current clustering"), QStringLiteral("project"));
}

void EvalReport::setBackend(const QString& backend) {
  const int i = m_backend->findData(backend);
  if (i >= 0) m_backend->setCurrentIndex(i);
}

bool EvalReport::run() {
  ClassifyOptions o;
  o.shots.clear();
  for (const QString& s : m_shots->text().split(QLatin1Char(','), Qt::SkipEmptyParts)) {
    bool ok = false;
    const int n = s.trimmed().toInt(&ok);
    if (!ok || n < 1) {
      m_status->setText(tr("Shots must be positive integers like 1,5,10."));
      return false;
    }
    o.shots.push_back(n);
  }
  o.repeats = m_repeats->value();
  if (o.shots.empty() || m_folder->text().isEmpty()) {
    m_status->setText(tr("Choose a folder of labelled patches and the shot counts."));
    return false;
  }
  EvalModelSpec spec;
  const QString kind = m_backend->currentData().toString();
  if (kind == QLatin1String("project")) {
    spec.project = m_projectPath.toStdString();
  } else {
    spec.backend.backend = kind.toStdString();
    if (kind == QLatin1String("resnet18")) spec.backend.weights = "random";
  }
  const std::string dir = m_folder->text().toStdString(), group = m_group->text().toStdString();
  auto out = std::make_shared<ClassifyResult>();
  const bool started = m_runner->start(tr("Evaluating (%1)").arg(m_backend->currentText()),
                                       [spec, dir, group, o, out](JobContext& ctx) {
                                         auto backend = openEvalBackend(spec, &ctx);
                                         *out = evaluateClassification(dir, group, *backend, o, ctx);
                                       });
  if (!started) {
    m_status->setText(tr("Another job is running; try again when it has finished."));
    return false;
  }
  m_run->setEnabled(false);
  m_status->setText(tr("Evaluating..."));
  auto conn = std::make_shared<QMetaObject::Connection>();
  *conn = connect(m_runner, &JobRunner::finished, this, [this, out, conn](bool ok, bool cancelled, const QString& msg) {
    disconnect(*conn);
    m_run->setEnabled(true);
    if (ok) {
      m_result = out;
      showResult();
    } else {
      m_status->setText(cancelled ? tr("Cancelled.") : msg);
    }
    Q_EMIT evaluated(ok);
  });
  return true;
}

void EvalReport::showResult() {
  const ClassifyResult& r = *m_result;
  m_table->setRowCount(static_cast<int>(r.results.size()));
  for (int i = 0; i < static_cast<int>(r.results.size()); ++i) {
    const ShotResult& s = r.results[static_cast<std::size_t>(i)];
    const QStringList cells = {QString::fromStdString(r.model), QString::number(s.shots), pm(s.accuracy),
                               pm(s.weightedPrecision), pm(s.weightedRecall), pm(s.weightedF1),
                               QString::number(s.macroF1.mean, 'f', 3), QString::number(s.queriesPerRepeat)};
    for (int c = 0; c < cells.size(); ++c) m_table->setItem(i, c, new QTableWidgetItem(cells[c]));
  }
  QString skipped;
  for (const auto& s : r.results)
    for (const auto& c : s.skippedClasses)
      skipped += tr(" %1 skipped at %2 shots (too few patches).").arg(QString::fromStdString(c)).arg(s.shots);
  m_status->setText(tr("%1 patches in %2 classes, descriptors in %3 s.%4")
                        .arg(r.patches)
                        .arg(r.classes.size())
                        .arg(r.describeSeconds, 0, 'f', 1)
                        .arg(skipped));
  m_shotPicker->blockSignals(true);
  m_shotPicker->clear();
  for (const auto& s : r.results) m_shotPicker->addItem(s.shots == 1 ? tr("1 shot") : tr("%1 shots").arg(s.shots));
  m_shotPicker->blockSignals(false);
  m_shotPicker->setCurrentIndex(0);
  showConfusion(0);
}

void EvalReport::showConfusion(int index) {
  if (!m_result || index < 0 || index >= static_cast<int>(m_result->results.size())) return;
  QStringList classes;
  for (const auto& c : m_result->classes) classes << QString::fromStdString(c);
  const ShotResult& s = m_result->results[static_cast<std::size_t>(index)];
  std::vector<std::vector<qint64>> m;
  for (const auto& row : s.confusion) m.emplace_back(row.begin(), row.end());
  m_confusion = renderConfusion(classes, m,
                                tr("%1, %2 shot%3, %4 repeats")
                                    .arg(QString::fromStdString(m_result->model))
                                    .arg(s.shots)
                                    .arg(s.shots == 1 ? QString() : QStringLiteral("s"))
                                    .arg(s.repeats.size()));
  m_picture->setPixmap(QPixmap::fromImage(m_confusion));
}

namespace {

// The picture's geometry: labels on the left and on top, then the n x n grid.
struct ConfusionLayout {
  QFont font;
  int label = 0, cell = 0, top = 0, left = 0, lineHeight = 0;
  explicit ConfusionLayout(const QStringList& classes) {
    font.setPixelSize(13);
    const QFontMetrics fm(font);
    for (const auto& c : classes) label = std::max(label, fm.horizontalAdvance(c));
    label += 16;
    lineHeight = fm.height();
    cell = std::max(48, fm.horizontalAdvance(QStringLiteral("000000")) + 12);
    top = label + lineHeight * 2 + 8;
    left = label + lineHeight + 8;
  }
  QRect cellRect(int row, int col) const { return QRect(left + col * cell, top + row * cell, cell, cell); }
};

}  // namespace

QRect EvalReport::confusionCellRect(const QStringList& classes, int row, int col) {
  return ConfusionLayout(classes).cellRect(row, col);
}

QImage EvalReport::renderConfusion(const QStringList& classes, const std::vector<std::vector<qint64>>& matrix,
                                   const QString& title) {
  const int n = classes.size();
  const ConfusionLayout g(classes);
  const QFont& font = g.font;
  const QFontMetrics fm(font);
  const int label = g.label, cell = g.cell, top = g.top, left = g.left;
  QImage img(left + n * cell + 12, top + n * cell + 12, QImage::Format_RGB32);
  img.fill(Qt::white);
  QPainter p(&img);
  p.setFont(font);
  p.setPen(Qt::black);
  p.drawText(QRect(0, 0, img.width(), fm.height() + 4), Qt::AlignCenter, title);
  p.drawText(QRect(left, fm.height() + 4, n * cell, fm.height()), Qt::AlignCenter, QObject::tr("predicted"));
  p.save();
  p.translate(4, top + n * cell / 2);
  p.rotate(-90);
  p.drawText(QRect(-n * cell / 2, 0, n * cell, fm.height()), Qt::AlignCenter, QObject::tr("true"));
  p.restore();
  for (int i = 0; i < n; ++i) {
    p.drawText(QRect(fm.height() + 4, top + i * cell, label - 8, cell), Qt::AlignVCenter | Qt::AlignRight, classes[i]);
    p.save();
    p.translate(left + i * cell + cell / 2 - fm.height() / 2, top - 6);
    p.rotate(-90);
    p.drawText(QRect(0, 0, label - 8, fm.height()), Qt::AlignVCenter | Qt::AlignLeft, classes[i]);
    p.restore();
  }
  for (int i = 0; i < n && i < static_cast<int>(matrix.size()); ++i) {
    qint64 rowSum = 0;
    for (qint64 v : matrix[static_cast<std::size_t>(i)]) rowSum += v;
    for (int j = 0; j < n && j < static_cast<int>(matrix[static_cast<std::size_t>(i)].size()); ++j) {
      const qint64 v = matrix[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
      const double share = rowSum > 0 ? static_cast<double>(v) / static_cast<double>(rowSum) : 0.0;
      // White (0) to dark blue (1).
      const QColor colour(static_cast<int>(255 - share * (255 - 8)), static_cast<int>(255 - share * (255 - 48)),
                          static_cast<int>(255 - share * (255 - 107)));
      const QRect r = g.cellRect(i, j);
      p.fillRect(r, colour);
      p.setPen(QColor(200, 200, 200));
      p.drawRect(r.adjusted(0, 0, -1, -1));
      p.setPen(share > 0.5 ? Qt::white : Qt::black);
      p.drawText(r, Qt::AlignCenter, QString::number(v));
    }
  }
  return img;
}

}  // namespace reef::ui
