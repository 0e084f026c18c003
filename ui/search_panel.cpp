#include "ui/widget_actions.h"
#include "ui/search_panel.h"

#include "ui/project_session.h"

#include <QAction>
#include <QComboBox>
#include <QDataStream>
#include <QDoubleSpinBox>
#include <QFile>
#include <QFileInfo>
#include <QFormLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QInputDialog>
#include <QLabel>
#include <QMimeData>
#include <QPushButton>
#include <QSettings>
#include <QSignalBlocker>
#include <QSplitter>
#include <QStyledItemDelegate>
#include <QTableView>
#include <QTimer>
#include <QUndoCommand>
#include <QUndoStack>
#include <QVBoxLayout>

#include <algorithm>
#include <optional>

#include "core/project/project.h"
#include "core/embed/descriptor.h"
#include "core/project/search_service.h"
#include "core/util/error.h"
#include "core/store/database.h"
#include "core/project/queries.h"
#include "ui/message_banner.h"

namespace reef::ui {

namespace {

const char* const kExemplarMime = "application/x-reefsearch-exemplars";
constexpr int kThumb = 56;

QImage toThumb(const cv::Mat& bgr) {
  QImage img(bgr.data, bgr.cols, bgr.rows, static_cast<int>(bgr.step), QImage::Format_BGR888);
  return img.scaled(kThumb, kThumb, Qt::KeepAspectRatio, Qt::SmoothTransformation).convertToFormat(QImage::Format_RGB32);
}

// Weights edit in a spin box with a sensible range (a weight must be > 0).
class WeightDelegate : public QStyledItemDelegate {
 public:
  using QStyledItemDelegate::QStyledItemDelegate;
  QWidget* createEditor(QWidget* parent, const QStyleOptionViewItem&, const QModelIndex&) const override {
    auto* s = new QDoubleSpinBox(parent);
    s->setRange(0.05, 100.0);
    s->setSingleStep(0.25);
    s->setDecimals(2);
    return s;
  }
};

}  // namespace

// --- ExemplarModel ----------------------------------------------------------------------------

ExemplarModel::ExemplarModel(QObject* parent) : QAbstractTableModel(parent) {}

void ExemplarModel::reload(Project* project, const std::string& search, const std::string& rankRule) {
  beginResetModel();
  m_rows.clear();
  m_fusion.clear();
  QHash<qint64, QImage> keep;
  if (project) {
    try {
      ReadTransaction snapshot(project->db());
      m_rows = listExemplars(*project, search);
      m_fusion = fusionWeights(m_rows, rankRule);
      m_sourceNames.clear();
      for (const SourceRow& r : listSources(*project))
        m_sourceNames.insert(r.id, QFileInfo(QString::fromStdString(r.path)).fileName());
      for (const Exemplar& e : m_rows) {
        if (m_thumbs.contains(e.id)) {
          keep.insert(e.id, m_thumbs.value(e.id));
          continue;
        }
        QImage t;
        try {
          t = toThumb(loadExemplarImage(*project, e));
        } catch (const std::exception&) {
          // An undecodable stored image paints as a placeholder; describing it reports the error.
        }
        keep.insert(e.id, t);
      }
    } catch (const std::exception&) {
      m_rows.clear();
      m_fusion.clear();
    }
  }
  if (m_fusion.size() != m_rows.size()) m_fusion.assign(m_rows.size(), 0.0);
  m_thumbs = keep;
  endResetModel();
}

int ExemplarModel::rowOf(qint64 id) const {
  for (size_t i = 0; i < m_rows.size(); ++i)
    if (m_rows[i].id == id) return static_cast<int>(i);
  return -1;
}

int ExemplarModel::rowCount(const QModelIndex& parent) const { return parent.isValid() ? 0 : static_cast<int>(m_rows.size()); }
int ExemplarModel::columnCount(const QModelIndex& parent) const { return parent.isValid() ? 0 : ColumnCount; }

QString ExemplarModel::describe(const Exemplar& e) const {
  QString where;
  const QString box = tr("[%1,%2 %3x%4]").arg(e.box.x).arg(e.box.y).arg(e.box.width).arg(e.box.height);
  switch (e.origin) {
    case ExemplarOrigin::Patch:
      where = tr("patch %1 · %2 frame %3").arg(e.patchId).arg(m_sourceNames.value(e.sourceId)).arg(e.frameIndex);
      break;
    case ExemplarOrigin::SourceFrame:
      where = tr("box on %1 frame %2 %3").arg(m_sourceNames.value(e.sourceId)).arg(e.frameIndex).arg(box);
      break;
    case ExemplarOrigin::File:
      where = tr("box on %1 frame %2 %3").arg(QFileInfo(QString::fromStdString(e.filePath)).fileName()).arg(e.frameIndex).arg(box);
      break;
  }
  if (!e.label.empty()) where = QString::fromStdString(e.label) + QStringLiteral(" · ") + where;
  return where;
}

QString ExemplarModel::brief(const Exemplar& e) const {
  QString what;
  switch (e.origin) {
    case ExemplarOrigin::Patch: what = tr("patch %1").arg(e.patchId); break;
    case ExemplarOrigin::SourceFrame: what = tr("box %1x%2").arg(e.box.width).arg(e.box.height); break;
    case ExemplarOrigin::File: what = QFileInfo(QString::fromStdString(e.filePath)).fileName(); break;
  }
  if (!e.label.empty()) what = QString::fromStdString(e.label);
  return what + QLatin1Char('\n') + tr("frame %1").arg(e.frameIndex);
}

QVariant ExemplarModel::data(const QModelIndex& index, int role) const {
  if (!index.isValid() || index.row() >= rowCount()) return {};
  const Exemplar& e = m_rows[static_cast<size_t>(index.row())];
  if (role == ExemplarIdRole) return QVariant::fromValue<qint64>(e.id);
  switch (index.column()) {
    case RankColumn:
      if (role == Qt::DisplayRole) return QStringLiteral("#%1").arg(e.rank);
      if (role == Qt::DecorationRole) return m_thumbs.value(e.id);
      if (role == Qt::ToolTipRole) return tr("Exemplar %1: drag to change its rank").arg(e.id);
      break;
    case OriginColumn:
      if (role == Qt::DisplayRole) return brief(e);
      if (role == Qt::ToolTipRole) return describe(e);
      break;
    case WeightColumn:
      if (role == Qt::DisplayRole) return QString::number(e.weight, 'f', 2);
      if (role == Qt::EditRole) return e.weight;
      if (role == Qt::ToolTipRole) return tr("Your weight for this exemplar (double-click to edit)");
      if (role == Qt::TextAlignmentRole) return int(Qt::AlignRight | Qt::AlignVCenter);
      break;
    case FusionColumn:
      if (role == Qt::DisplayRole) return QString::number(m_fusion[static_cast<size_t>(index.row())], 'f', 3);
      if (role == Qt::ToolTipRole) return tr("Fusion weight: rank weight within its group x your weight");
      if (role == Qt::TextAlignmentRole) return int(Qt::AlignRight | Qt::AlignVCenter);
      break;
    case NegativeColumn:
      if (role == Qt::CheckStateRole) return e.negative ? Qt::Checked : Qt::Unchecked;
      if (role == Qt::ToolTipRole) return tr("Negative exemplar: subtracted from the heatmap");
      break;
    default: break;
  }
  if (role == Qt::BackgroundRole && e.negative) return QColor(255, 228, 228);
  return {};
}

QVariant ExemplarModel::headerData(int section, Qt::Orientation orientation, int role) const {
  if (orientation != Qt::Horizontal || role != Qt::DisplayRole) return QAbstractTableModel::headerData(section, orientation, role);
  switch (section) {
    case RankColumn: return tr("Rank");
    case OriginColumn: return tr("From");
    case WeightColumn: return tr("Weight");
    case FusionColumn: return tr("Fusion");
    case NegativeColumn: return tr("Not this");
    default: return {};
  }
}

Qt::ItemFlags ExemplarModel::flags(const QModelIndex& index) const {
  if (!index.isValid()) return Qt::ItemIsDropEnabled;
  Qt::ItemFlags f = Qt::ItemIsEnabled | Qt::ItemIsSelectable | Qt::ItemIsDragEnabled | Qt::ItemIsDropEnabled;
  if (index.column() == WeightColumn) f |= Qt::ItemIsEditable;
  if (index.column() == NegativeColumn) f |= Qt::ItemIsUserCheckable;
  return f;
}

bool ExemplarModel::setData(const QModelIndex& index, const QVariant& value, int role) {
  if (!index.isValid()) return false;
  const qint64 id = idAt(index.row());
  if (index.column() == WeightColumn && role == Qt::EditRole && onWeight) return onWeight(id, value.toDouble());
  if (index.column() == NegativeColumn && role == Qt::CheckStateRole && onNegative)
    return onNegative(id, value.toInt() == Qt::Checked);
  return false;
}

QStringList ExemplarModel::mimeTypes() const { return {QString::fromLatin1(kExemplarMime)}; }

QMimeData* ExemplarModel::mimeData(const QModelIndexList& indexes) const {
  QVector<qint64> ids;
  for (const QModelIndex& i : indexes) {
    qint64 id = idAt(i.row());
    if (!ids.contains(id)) ids << id;
  }
  std::sort(ids.begin(), ids.end(), [this](qint64 a, qint64 b) { return rowOf(a) < rowOf(b); });
  auto* m = new QMimeData;
  QByteArray bytes;
  QDataStream out(&bytes, QIODevice::WriteOnly);
  out << ids;
  m->setData(QString::fromLatin1(kExemplarMime), bytes);
  return m;
}

bool ExemplarModel::canDropMimeData(const QMimeData* data, Qt::DropAction, int, int, const QModelIndex&) const {
  return data && data->hasFormat(QString::fromLatin1(kExemplarMime));
}

std::vector<std::int64_t> ExemplarModel::orderAfterMove(const std::vector<std::int64_t>& ids, int before) const {
  std::vector<std::int64_t> rest;
  int insertAt = 0;
  for (int r = 0; r < rowCount(); ++r) {
    const std::int64_t id = idAt(r);
    if (std::find(ids.begin(), ids.end(), id) != ids.end()) continue;
    if (r < before) ++insertAt;
    rest.push_back(id);
  }
  rest.insert(rest.begin() + insertAt, ids.begin(), ids.end());
  return rest;
}

bool ExemplarModel::dropMimeData(const QMimeData* data, Qt::DropAction action, int row, int, const QModelIndex& parent) {
  if (!canDropMimeData(data, action, row, 0, parent) || !onReorder) return false;
  QVector<qint64> ids;
  QDataStream in(data->data(QString::fromLatin1(kExemplarMime)));
  in >> ids;
  if (ids.isEmpty()) return false;
  const int before = row >= 0 ? row : parent.isValid() ? parent.row() : rowCount();
  std::vector<std::int64_t> moved(ids.begin(), ids.end());
  std::vector<std::int64_t> order = orderAfterMove(moved, before);
  auto reorder = onReorder;
  QTimer::singleShot(0, this, [reorder, order] { reorder(order); });
  return true;
}

// --- SearchPanel ------------------------------------------------------------------------------

SearchPanel::SearchPanel(ProjectSession* session, QWidget* parent) : QWidget(parent) {
  setObjectName(QStringLiteral("searchPanel"));
  setMinimumWidth(440);
  m_undo = session->exemplarUndo();  // the document's; cleared when the project closes
  m_model = new ExemplarModel(this);
  m_model->onWeight = [this](qint64 id, double w) {
    return run(tr("Set the weight"), [&] { setExemplarWeight(*m_project, id, w); });
  };
  m_model->onNegative = [this](qint64 id, bool n) {
    return run(n ? tr("Mark as negative") : tr("Mark as positive"), [&] { setExemplarNegative(*m_project, id, n); });
  };
  m_model->onReorder = [this](const std::vector<std::int64_t>& ids) {
    run(tr("Reorder"), [&] { reorderExemplars(*m_project, m_search.toStdString(), ids); });
  };

  m_searches = new QComboBox(this);
  m_searches->setObjectName(QStringLiteral("searchName"));
  m_newSearch = new QPushButton(tr("New..."), this);
  m_table = new QTableView(this);
  m_table->setObjectName(QStringLiteral("exemplarTable"));
  m_table->setModel(m_model);
  m_table->setItemDelegateForColumn(ExemplarModel::WeightColumn, new WeightDelegate(m_table));
  m_table->setSelectionBehavior(QAbstractItemView::SelectRows);
  m_table->setSelectionMode(QAbstractItemView::ExtendedSelection);
  m_table->setDragEnabled(true);
  m_table->setAcceptDrops(true);
  m_table->setDropIndicatorShown(true);
  m_table->setDragDropMode(QAbstractItemView::DragDrop);
  m_table->setDefaultDropAction(Qt::MoveAction);
  m_table->setDragDropOverwriteMode(false);
  m_table->setIconSize(QSize(kThumb, kThumb));
  m_table->verticalHeader()->hide();
  m_table->verticalHeader()->setDefaultSectionSize(kThumb + 6);
  m_table->horizontalHeader()->setSectionResizeMode(ExemplarModel::OriginColumn, QHeaderView::Stretch);
  for (int c : {int(ExemplarModel::RankColumn), int(ExemplarModel::WeightColumn), int(ExemplarModel::FusionColumn),
                int(ExemplarModel::NegativeColumn)})
    m_table->horizontalHeader()->setSectionResizeMode(c, QHeaderView::ResizeToContents);
  m_table->setEditTriggers(QAbstractItemView::DoubleClicked | QAbstractItemView::EditKeyPressed |
                           QAbstractItemView::SelectedClicked);
  m_table->setWordWrap(true);
  m_table->setMinimumHeight(3 * (kThumb + 6) + m_table->horizontalHeader()->sizeHint().height() + 4);
  m_table->setTextElideMode(Qt::ElideRight);
  m_table->setToolTip(tr("Exemplars by rank: E / Shift+E on sequences in the workbench, or a box drawn on a frame "
                         "in the preview. Drag rows (or Ctrl+Up / Ctrl+Down) to reorder, Delete removes, "
                         "double-click a weight to edit it."));

  m_up = new QPushButton(tr("Up"), this);
  m_up->setToolTip(tr("Move up one rank (Ctrl+Up)"));
  m_down = new QPushButton(tr("Down"), this);
  m_down->setToolTip(tr("Move down one rank (Ctrl+Down)"));
  m_remove = new QPushButton(tr("Remove"), this);
  m_remove->setToolTip(tr("Remove the selected exemplars (Delete)"));
  m_summary = new QLabel(this);
  m_summary->setObjectName(QStringLiteral("searchSummary"));
  m_summary->setWordWrap(true);

  m_rankRule = new QComboBox(this);
  m_rankRule->addItem(tr("1 / rank"), QStringLiteral("inverse"));
  m_rankRule->addItem(tr("linear"), QStringLiteral("linear"));
  m_rankRule->addItem(tr("equal"), QStringLiteral("equal"));
  m_rankRule->setToolTip(tr("Weight of rank r among n exemplars of its group: 1/r, (n - r + 1)/n, or 1"));
  m_gain = new QDoubleSpinBox(this);
  m_gain->setRange(0.0, 10.0);
  m_gain->setSingleStep(0.25);
  m_gain->setToolTip(tr("How strongly the negatives' mean map is subtracted"));
  m_fit = new QComboBox(this);
  m_fit->addItem(tr("letterbox"), QStringLiteral("letterbox"));
  m_fit->addItem(tr("crop the centre"), QStringLiteral("crop"));
  m_fit->addItem(tr("squash (the paper's)"), QStringLiteral("squash"));
  m_fit->setToolTip(tr("How a frame reaches the 512x512 square: letterbox keeps everything (padding), crop cuts the "
                       "long side, squash stretches it"));
  m_centre = new QComboBox(this);
  m_centre->setObjectName(QStringLiteral("searchCentre"));
  m_centre->addItem(tr("against the frame's mean"), QStringLiteral("frame"));
  m_centre->addItem(tr("raw cosine"), QStringLiteral("none"));
  m_centre->setToolTip(tr("Heatmap contrast: subtract the frame's mean descriptor from the frame and the exemplars "
                          "before comparing them (a place scores how it stands out the way the exemplar does), or "
                          "compare the raw descriptors (high almost everywhere)"));
  m_hold = new QDoubleSpinBox(this);
  m_hold->setRange(0.1, 600.0);
  m_hold->setSuffix(tr(" s"));
  m_hold->setToolTip(tr("How long a roll is held before the next decision (the paper: 10 s)"));
  m_modelChoice = new QComboBox(this);
  m_modelChoice->setObjectName(QStringLiteral("searchModel"));
  m_modelChoice->setSizeAdjustPolicy(QComboBox::AdjustToMinimumContentsLengthWithIcon);
  m_modelChoice->setMinimumContentsLength(16);
  m_modelChoice->setToolTip(tr("The operator this search describes frames and exemplars with, in the preview and in "
                               "its dive pack: the model of the project's current clustering, or any classic or "
                               "resnet18 model of the project, such as one that Pipeline > Train... taught"));
  m_modelLabel = new QLabel(this);
  m_modelLabel->setObjectName(QStringLiteral("searchModelProblem"));
  m_modelLabel->setTextFormat(Qt::RichText);  // the text is HTML-escaped
  m_modelLabel->setWordWrap(true);

  auto* searchRow = new QHBoxLayout;
  searchRow->addWidget(new QLabel(tr("<b>Search</b>"), this));
  searchRow->addWidget(m_searches, 1);
  searchRow->addWidget(m_newSearch);
  auto* buttons = new QHBoxLayout;
  buttons->addWidget(m_up);
  buttons->addWidget(m_down);
  buttons->addStretch();
  buttons->addWidget(m_remove);
  auto* settings = new QGroupBox(tr("Fusion and steering"), this);
  auto* form = new QFormLayout(settings);
  form->addRow(tr("Rank weights:"), m_rankRule);
  form->addRow(tr("Negative gain:"), m_gain);
  form->addRow(tr("Frame fit:"), m_fit);
  form->addRow(tr("Similarity:"), m_centre);
  form->addRow(tr("Roll hold:"), m_hold);
  form->addRow(tr("Model:"), m_modelChoice);
  form->addRow(m_modelLabel);
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(4, 4, 4, 4);
  layout->addLayout(searchRow);
  layout->addWidget(m_table, 1);
  layout->addLayout(buttons);
  layout->addWidget(m_summary);
  layout->addWidget(settings);

  connect(m_searches, qOverload<int>(&QComboBox::activated), this, [this](int i) { setSearch(m_searches->itemText(i)); });
  connect(m_newSearch, &QPushButton::clicked, this, [this] {
    bool ok = false;
    QString name = QInputDialog::getText(this, tr("New search"), tr("Name of the search:"), QLineEdit::Normal, QString(), &ok);
    if (ok && !name.trimmed().isEmpty()) setSearch(name.trimmed());
  });
  connect(m_up, &QPushButton::clicked, this, [this] { moveRow(currentRow(), currentRow() - 1); });
  connect(m_down, &QPushButton::clicked, this, [this] { moveRow(currentRow(), currentRow() + 1); });
  connect(m_remove, &QPushButton::clicked, this, [this] {
    QVector<qint64> ids;
    for (const QModelIndex& i : m_table->selectionModel()->selectedRows()) ids << m_model->idAt(i.row());
    if (ids.isEmpty()) return;
    m_undo->beginMacro(tr("Remove %n exemplar(s)", nullptr, ids.size()));  // one undo for the selection
    for (qint64 id : ids) removeRow(m_model->rowOf(id));
    m_undo->endMacro();
  });
  auto addAction = [this](const QKeySequence& key, std::function<void()> f) {
    addPanelAction(this, m_table, QString(), QString(), key, std::move(f));
  };
  addAction(QKeySequence::Delete, [this] { m_remove->click(); });
  addAction(QKeySequence(tr("Ctrl+Up")), [this] { m_up->click(); });
  addAction(QKeySequence(tr("Ctrl+Down")), [this] { m_down->click(); });
  connect(m_rankRule, qOverload<int>(&QComboBox::currentIndexChanged), this, [this] { saveSettings(); });
  connect(m_gain, qOverload<double>(&QDoubleSpinBox::valueChanged), this, [this] { saveSettings(); });
  connect(m_fit, qOverload<int>(&QComboBox::currentIndexChanged), this, [this] { saveSettings(); });
  connect(m_hold, qOverload<double>(&QDoubleSpinBox::valueChanged), this, [this] { saveSettings(); });
  connect(m_centre, qOverload<int>(&QComboBox::currentIndexChanged), this, [this] { saveSettings(); });
  connect(m_modelChoice, qOverload<int>(&QComboBox::currentIndexChanged), this, [this] { saveSettings(); });
  setProject(nullptr);
}

void SearchPanel::setProject(Project* project) {
  m_project = project;
  m_search = QStringLiteral("default");
  setEnabled(project != nullptr);
  reload();
}

int SearchPanel::currentRow() const {
  QModelIndex i = m_table->currentIndex();
  return i.isValid() ? i.row() : -1;
}

// One exemplar edit as an undo command: the search before and after, put back by undo / redo.
class ExemplarEditCommand : public QUndoCommand {
 public:
  ExemplarEditCommand(SearchPanel* panel, const QString& text, SearchSnapshot before, SearchSnapshot after, bool settings)
      : QUndoCommand(text), m_panel(panel), m_before(std::move(before)), m_after(std::move(after)), m_settings(settings) {}
  void undo() override { m_panel->restoreSnapshot(m_before, text(), true); }
  void redo() override {
    if (m_first) {  // the edit itself already ran
      m_first = false;
      return;
    }
    m_panel->restoreSnapshot(m_after, text(), false);
  }
  int id() const override { return m_settings ? 1 : -1; }
  bool mergeWith(const QUndoCommand* other) override {
    const auto* o = static_cast<const ExemplarEditCommand*>(other);
    if (!o->m_settings || o->m_after.search != m_after.search) return false;
    m_after = o->m_after;
    return true;
  }

 private:
  SearchPanel* m_panel;
  SearchSnapshot m_before, m_after;
  bool m_settings;
  bool m_first = true;
};

bool SearchPanel::run(const QString& what, const std::function<void()>& edit, bool settingsEdit) {
  if (!m_project) {
    m_lastError = tr("Open a project first.");
    Q_EMIT statusMessage(m_lastError);
    return false;
  }
  const std::string search = m_search.toStdString();
  SearchSnapshot before;
  try {
    before = snapshotSearch(*m_project, search);
    edit();
  } catch (const std::exception& e) {
    m_lastError = tr("%1: %2").arg(what, QString::fromUtf8(e.what()));
    Q_EMIT statusMessage(m_lastError);
    reload();
    return false;
  }
  m_lastError.clear();
  try {
    SearchSnapshot after = snapshotSearch(*m_project, search);
    if (after != before) {
      m_undo->push(new ExemplarEditCommand(this, what, std::move(before), std::move(after), settingsEdit));
      if (!settingsEdit) Q_EMIT statusMessage(tr("%1: done (Ctrl+Z undoes it).").arg(what));
    }
  } catch (const std::exception& e) {
    Q_EMIT statusMessage(tr("%1: done, but it cannot be undone (%2)").arg(what, QString::fromUtf8(e.what())));
  }
  reload();
  Q_EMIT exemplarsChanged();
  return true;
}

bool SearchPanel::restoreSnapshot(const SearchSnapshot& snapshot, const QString& what, bool undo) {
  const QString verb = undo ? tr("Undo") : tr("Redo");
  const QString done = undo ? tr("Undone") : tr("Redone");
  try {
    if (!m_project) throw Error("no project is open");
    restoreSearch(*m_project, snapshot);
  } catch (const std::exception& e) {
    // The project changed under the history (another program, a deleted patch): the history is
    // dropped (after this command returns) so it never replays onto a state it does not know.
    m_lastError = tr("%1 %2: refused, nothing changed (%3); the exemplar history was cleared").arg(verb, what, QString::fromUtf8(e.what()));
    Q_EMIT statusMessage(m_lastError);
    QTimer::singleShot(0, m_undo, &QUndoStack::clear);
    return false;
  }
  m_lastError.clear();
  const QString search = QString::fromStdString(snapshot.search);
  if (search != m_search) {
    m_search = search;
    fillSearches();
  }
  reload();
  Q_EMIT exemplarsChanged();
  Q_EMIT searchChanged(m_search, m_settings.holdSeconds);  // the preview follows the search and its hold time
  Q_EMIT statusMessage(tr("%1: %2 (search '%3').").arg(done, what, search));
  return true;
}

void SearchPanel::fillSearches() {
  QSignalBlocker block(m_searches);
  m_searches->clear();
  if (!m_project) return;
  try {
    for (const auto& s : listSearches(*m_project)) m_searches->addItem(QString::fromStdString(s));
  } catch (const std::exception& e) {
    Q_EMIT statusMessage(QString::fromUtf8(e.what()));
  }
  if (m_searches->findText(m_search) < 0) m_searches->addItem(m_search);
  m_searches->setCurrentIndex(m_searches->findText(m_search));
}

QString SearchPanel::stateSignature() const {
  std::string s = m_settings.toJson().dump();
  for (const auto& e : m_model->exemplars()) s += "\n" + e.toJson().dump();
  return QString::fromStdString(s);
}

void SearchPanel::reload() {
  const int row = currentRow();
  m_filling = true;
  fillSearches();
  m_settings = SearchSettings();
  m_settings.name = m_search.toStdString();
  m_settingsRead = false;
  if (m_project) {
    try {
      m_settings = searchSettings(*m_project, m_search.toStdString());
      m_settingsRead = true;
    } catch (const std::exception& e) {
      Q_EMIT statusMessage(QString::fromUtf8(e.what()));
    }
  }
  showSettings();
  m_model->reload(m_project, m_search.toStdString(), m_settings.rankRule);
  if (row >= 0 && row < m_model->rowCount()) m_table->setCurrentIndex(m_model->index(row, 0));
  int pos = 0, neg = 0;
  for (const auto& e : m_model->exemplars()) (e.negative ? neg : pos)++;
  m_summary->setText(m_model->rowCount() == 0
                         ? tr("No exemplars yet: E / Shift+E on sequences in the workbench, or draw a box on a "
                              "frame in the preview.")
                         : tr("%1 positive, %2 negative. Heatmap: weighted mean of the positives minus %3 x that "
                              "of the negatives.")
                               .arg(pos)
                               .arg(neg)
                               .arg(m_settings.negativeGain, 0, 'g', 3));
  m_filling = false;
}

void SearchPanel::showSettings() {
  const bool was = m_filling;
  m_filling = true;
  QSignalBlocker b1(m_rankRule), b2(m_gain), b3(m_fit), b4(m_hold), b5(m_centre), b6(m_modelChoice);
  m_centre->setCurrentIndex(std::max(0, m_centre->findData(QString::fromLatin1(centreName(m_settings.centre)))));
  m_rankRule->setCurrentIndex(std::max(0, m_rankRule->findData(QString::fromStdString(m_settings.rankRule))));
  m_gain->setValue(m_settings.negativeGain);
  m_fit->setCurrentIndex(std::max(0, m_fit->findData(QString::fromLatin1(fitModeName(m_settings.fit)))));
  m_hold->setValue(m_settings.holdSeconds);
  // The clustering's model, looked up once for the combo and (a search on it) the resolved model.
  std::optional<SearchModel> clustering;
  QString listFailure;
  if (m_project) {
    try {
      clustering = searchModelNamed(*m_project, "");
    } catch (const std::exception& e) {
      listFailure = QString::fromUtf8(e.what());
    }
  }
  fillModels(clustering ? &*clustering : nullptr, listFailure);
  QString problem;
  m_resolvedModel.clear();
  if (m_project) {
    try {
      const SearchModel m = !m_settingsRead                        ? resolveSearchModel(*m_project, m_search.toStdString())
                            : m_settings.model.empty() && clustering ? *clustering
                                                                     : searchModelNamed(*m_project, m_settings.model);
      m_resolvedModel = QString::fromStdString(m.name);
      if (!describableBackend(m.backend))
        problem = tr("This search cannot describe frames with %1 (%2): that model holds stored embeddings only; choose "
                     "a classic or resnet18 model.")
                      .arg(QString::fromStdString(m.name).toHtmlEscaped(), QString::fromStdString(m.backend).toHtmlEscaped());
    } catch (const std::exception& e) {
      problem = tr("This model cannot be used: %1").arg(QString::fromUtf8(e.what()).toHtmlEscaped());
    }
  }
  m_modelLabel->setText(problem);
  m_modelLabel->setVisible(!problem.isEmpty());
  m_filling = was;
}

void SearchPanel::saveSettings() {
  if (m_filling || !m_project) return;
  SearchSettings s = m_settings;
  s.name = m_search.toStdString();
  s.rankRule = m_rankRule->currentData().toString().toStdString();
  s.negativeGain = m_gain->value();
  s.fit = parseFitMode(m_fit->currentData().toString().toStdString());
  s.centre = parseCentre(m_centre->currentData().toString().toStdString());
  const bool holdChanged = s.holdSeconds != m_hold->value();
  s.holdSeconds = m_hold->value();
  s.model = m_modelChoice->currentData().toString().toStdString();
  // A change of model is an undo step of its own (not merged with the settings edits around it).
  const bool modelChanged = s.model != m_settings.model;
  const QString what = !modelChanged   ? tr("Save the search settings")
                       : s.model.empty() ? tr("Search with the clustering's model")
                                         : tr("Search with %1").arg(QString::fromStdString(s.model));
  if (run(what, [&] { setSearchSettings(*m_project, s); }, !modelChanged) && holdChanged)
    Q_EMIT searchChanged(m_search, m_settings.holdSeconds);
}

// The models a search can use: the clustering's (shown by name), then every classic and resnet18
// model of the project by id (a trained one says so). A stored choice the search cannot use (a
// model that holds stored embeddings only, or one no longer there) stays listed and says why, so the
// combo shows what the search has.
void SearchPanel::fillModels(const SearchModel* clusteringModel, const QString& failure) {
  QSignalBlocker block(m_modelChoice);
  m_modelChoice->clear();
  if (!m_project) return;
  QString clustering = QStringLiteral("?");
  std::vector<ModelRow> models;
  try {
    if (!clusteringModel) throw Error(failure.toStdString());
    // Without a clustering that has a model (none yet, or only imported labels): plain classic.
    clustering = clusteringModel->modelId == 0
                     ? tr("%1, as it has no model").arg(QString::fromStdString(clusteringModel->name))
                     : QString::fromStdString(clusteringModel->name);
    models = listModels(*m_project);
  } catch (const std::exception& e) {
    Q_EMIT statusMessage(tr("Cannot list the project's models: %1").arg(QString::fromUtf8(e.what())));
  }
  m_modelChoice->addItem(tr("the clustering's (%1)").arg(clustering), QString());
  const QString chosen = QString::fromStdString(m_settings.model);
  QString chosenLabel = tr("%1 (not in the project)").arg(chosen);
  for (const ModelRow& m : models) {
    const QString name = QString::fromStdString(m.name), backend = QString::fromStdString(m.backend);
    if (!describableBackend(m.backend)) {  // stored embeddings only
      if (name == chosen) chosenLabel = tr("%1 (%2: stored embeddings only, cannot search)").arg(name, backend);
      continue;
    }
    m_modelChoice->addItem(m.trained ? tr("%1 (%2, trained)").arg(name, backend) : tr("%1 (%2)").arg(name, backend), name);
  }
  int at = m_modelChoice->findData(chosen);
  if (at < 0) {
    m_modelChoice->addItem(chosenLabel, chosen);
    at = m_modelChoice->count() - 1;
  }
  m_modelChoice->setCurrentIndex(at);
}

bool SearchPanel::setModelName(const QString& name) {
  const int i = m_modelChoice->findData(name);
  if (i < 0) {
    m_lastError = tr("no model '%1' to search with").arg(name);
    return false;
  }
  m_lastError.clear();
  m_modelChoice->setCurrentIndex(i);
  return m_lastError.isEmpty();
}

bool SearchPanel::setSearch(const QString& name) {
  if (name.trimmed().isEmpty()) return false;
  m_search = name.trimmed();
  reload();
  Q_EMIT searchChanged(m_search, m_settings.holdSeconds);
  return true;
}

bool SearchPanel::setRankRule(const QString& rule) {
  int i = m_rankRule->findData(rule);
  if (i < 0) return false;
  m_rankRule->setCurrentIndex(i);
  return m_lastError.isEmpty();
}

bool SearchPanel::setNegativeGain(double gain) {
  m_gain->setValue(gain);
  return m_lastError.isEmpty();
}

bool SearchPanel::addSequences(const QVector<qint64>& sequences, bool negative, bool allPatches) {
  if (sequences.isEmpty()) {
    m_lastError = tr("Select sequences first.");
    Q_EMIT statusMessage(m_lastError);
    return false;
  }
  ExemplarAdd add;
  add.negative = negative;
  size_t added = 0;
  bool ok = run(negative ? tr("Add negative exemplars of %n sequence(s)", nullptr, sequences.size())
                         : tr("Add exemplars of %n sequence(s)", nullptr, sequences.size()), [&] {
    for (qint64 s : sequences) added += addSequenceExemplars(*m_project, m_search.toStdString(), s, allPatches, add).size();
  });
  if (ok)
    Q_EMIT statusMessage(tr("Added %n exemplar(s) to search '%1' (Ctrl+Z in the search tab undoes it)", nullptr,
                            static_cast<int>(added)).arg(m_search));
  return ok;
}

bool SearchPanel::addPatch(qint64 patchId, bool negative) {
  ExemplarAdd add;
  add.negative = negative;
  return run(tr("Add an exemplar"), [&] { addPatchExemplar(*m_project, m_search.toStdString(), patchId, add); });
}

bool SearchPanel::addBox(const PreviewSource& source, qint64 frame, const QRect& box, bool negative) {
  ExemplarAdd add;
  add.negative = negative;
  const cv::Rect r(box.x(), box.y(), box.width(), box.height());
  bool ok = run(tr("Add the box"), [&] {
    if (source.isFile()) addFileBoxExemplar(*m_project, m_search.toStdString(), source.path.toStdString(), frame, r, add);
    else addSourceBoxExemplar(*m_project, m_search.toStdString(), source.sourceId, frame, r, add);
  });
  if (ok) Q_EMIT statusMessage(tr("Added a box exemplar to search '%1'").arg(m_search));
  return ok;
}

bool SearchPanel::addExemplarOfClass(const QString& labelsCsv, const QString& className) {
  if (!m_project) return false;
  QFile f(labelsCsv);
  if (!f.open(QIODevice::ReadOnly | QIODevice::Text)) {
    m_lastError = tr("%1: cannot read the labels").arg(labelsCsv);
    Q_EMIT statusMessage(m_lastError);
    return false;
  }
  qint64 best = 0, bestLength = 0;
  while (!f.atEnd()) {
    const QList<QByteArray> cells = f.readLine().trimmed().split(',');
    bool ok = false;
    const qint64 seq = cells.size() == 2 ? cells[0].toLongLong(&ok) : 0;
    if (!ok || QString::fromUtf8(cells[1]) != className) continue;
    const qint64 length = sequenceLength(*m_project, static_cast<std::int64_t>(seq));
    if (length > bestLength) {
      best = seq;
      bestLength = length;
    }
  }
  if (!best) {
    m_lastError = tr("%1: no sequence of class %2").arg(labelsCsv, className);
    Q_EMIT statusMessage(m_lastError);
    return false;
  }
  return addSequences({best}, false);
}

bool SearchPanel::moveRow(int row, int toRow) {
  if (row < 0 || row >= m_model->rowCount() || toRow < 0 || toRow >= m_model->rowCount() || row == toRow) return false;
  const qint64 id = m_model->idAt(row);
  bool ok = run(tr("Move"), [&] { moveExemplar(*m_project, id, toRow + 1); });
  if (ok) m_table->setCurrentIndex(m_model->index(m_model->rowOf(id), 0));
  return ok;
}

bool SearchPanel::setWeight(int row, double weight) {
  if (row < 0 || row >= m_model->rowCount()) return false;
  return m_model->setData(m_model->index(row, ExemplarModel::WeightColumn), weight, Qt::EditRole);
}

bool SearchPanel::setNegative(int row, bool negative) {
  if (row < 0 || row >= m_model->rowCount()) return false;
  return m_model->setData(m_model->index(row, ExemplarModel::NegativeColumn), negative ? Qt::Checked : Qt::Unchecked,
                          Qt::CheckStateRole);
}

bool SearchPanel::removeRow(int row) {
  if (row < 0 || row >= m_model->rowCount()) return false;
  const qint64 id = m_model->idAt(row);
  return run(tr("Remove an exemplar"), [&] { removeExemplar(*m_project, id); });
}

QVector<PreviewPanel::KnownBox> SearchPanel::knownBoxes() const {
  QVector<PreviewPanel::KnownBox> out;
  for (const Exemplar& e : m_model->exemplars()) {
    PreviewPanel::KnownBox k;
    k.sourceId = e.origin == ExemplarOrigin::File ? 0 : e.sourceId;
    k.file = QString::fromStdString(e.filePath);
    k.frame = e.frameIndex;
    k.rect = QRect(e.box.x, e.box.y, e.box.width, e.box.height);
    k.negative = e.negative;
    k.rank = e.rank;
    out << k;
  }
  return out;
}

}  // namespace reef::ui
