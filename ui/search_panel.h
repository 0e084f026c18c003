#pragma once
// The search panel: which search, its exemplars in rank order (thumbnail, rank, where it came from,
// user weight, the fusion weight it gets, the "not this" flag), drag or Ctrl+Up/Down to reorder,
// Delete to remove, and the search's settings (rank rule, negative gain, frame fit, steering hold).
// Every change is one call of core/project/search_service.h on the panel's project connection (one
// transaction each), then the list is re-read and exemplarsChanged() tells the preview.
// SearchTab puts the panel next to the live preview (preview_view.h) and is what the main window
// shows; the workbench's "Use as exemplar" (E / Shift+E) lands in addSequences().

#include <QAbstractTableModel>
#include <QHash>
#include <QImage>
#include <QString>
#include <QVector>
#include <QWidget>

#include <functional>
#include <memory>
#include <vector>

#include "core/project/search_service.h"
#include "core/search/exemplars.h"
#include "ui/preview_view.h"

class QComboBox;
class QDoubleSpinBox;
class QUndoStack;
class QLabel;
class QPushButton;
class QTableView;
class QSplitter;

namespace reef {
class Project;
}

namespace reef::ui {

class MessageBanner;
class ProjectSession;

class ExemplarModel : public QAbstractTableModel {
  Q_OBJECT
 public:
  enum Column { RankColumn, OriginColumn, WeightColumn, FusionColumn, NegativeColumn, ColumnCount };
  enum Role { ExemplarIdRole = Qt::UserRole + 1 };
  explicit ExemplarModel(QObject* parent = nullptr);

  // Re-reads the search's exemplars (a reset; thumbnails are kept by exemplar id).
  void reload(Project* project, const std::string& search, const std::string& rankRule);
  const std::vector<Exemplar>& exemplars() const { return m_rows; }
  qint64 idAt(int row) const { return m_rows[static_cast<size_t>(row)].id; }
  int rowOf(qint64 id) const;
  // Edits go to these callbacks (the panel writes the project); reorder gets the new id order.
  std::function<bool(qint64 id, double weight)> onWeight;
  std::function<bool(qint64 id, bool negative)> onNegative;
  std::function<void(const std::vector<std::int64_t>& ids)> onReorder;

  int rowCount(const QModelIndex& parent = QModelIndex()) const override;
  int columnCount(const QModelIndex& parent = QModelIndex()) const override;
  QVariant data(const QModelIndex& index, int role) const override;
  QVariant headerData(int section, Qt::Orientation orientation, int role) const override;
  Qt::ItemFlags flags(const QModelIndex& index) const override;
  bool setData(const QModelIndex& index, const QVariant& value, int role) override;
  QStringList mimeTypes() const override;
  QMimeData* mimeData(const QModelIndexList& indexes) const override;
  bool canDropMimeData(const QMimeData* data, Qt::DropAction action, int row, int column, const QModelIndex& parent) const override;
  // Dropping rows before `row` (or onto a row: before it) reorders; the write is queued so the
  // view's drag finishes first.
  bool dropMimeData(const QMimeData* data, Qt::DropAction action, int row, int column, const QModelIndex& parent) override;
  Qt::DropActions supportedDropActions() const override { return Qt::MoveAction; }
  Qt::DropActions supportedDragActions() const override { return Qt::MoveAction; }
  // The order after moving the exemplars `ids` before row `before` (rowCount() = to the end).
  std::vector<std::int64_t> orderAfterMove(const std::vector<std::int64_t>& ids, int before) const;

 private:
  QString describe(const Exemplar& e) const;  // full, for the tooltip
  QString brief(const Exemplar& e) const;     // two short lines, for the cell
  std::vector<Exemplar> m_rows;
  std::vector<double> m_fusion;
  QHash<qint64, QImage> m_thumbs;
  QHash<qint64, QString> m_sourceNames;
};

class SearchPanel : public QWidget {
  Q_OBJECT
 public:
  // Its edits go on the session's exemplar undo stack (`session` must outlive the panel).
  explicit SearchPanel(ProjectSession* session, QWidget* parent = nullptr);

  // The project connection to use (the session's, set by the search tab; GUI thread); nullptr: none.
  void setProject(Project* project);
  QString search() const { return m_search; }
  // Switches to (or creates, when new) a search.
  bool setSearch(const QString& name);
  SearchSettings settings() const { return m_settings; }

  // --- adds (append at the end of the ranking; false with lastError() when refused) ---------
  // Each sequence's middle patch, or every patch of it (allPatches), in the given order.
  bool addSequences(const QVector<qint64>& sequences, bool negative, bool allPatches = false);
  bool addPatch(qint64 patchId, bool negative);
  // A box on a frame of a project source or of a file (as the preview shows it).
  bool addBox(const PreviewSource& source, qint64 frame, const QRect& box, bool negative);
  // For the demo: the middle patch of the longest sequence whose true class in a labels CSV
  // ("sequence_id,class", as `reefsearch demo` writes) is `className`. False when none is found.
  bool addExemplarOfClass(const QString& labelsCsv, const QString& className);

  // --- edits by row -------------------------------------------------------------------------
  bool moveRow(int row, int toRow);
  bool setWeight(int row, double weight);
  bool setNegative(int row, bool negative);
  bool removeRow(int row);
  bool setRankRule(const QString& rule);
  bool setNegativeGain(double gain);
  // The model the search describes frames and exemplars with (its settings' model): a model's
  // name, or "" for the model of the project's current clustering. False when no such model is
  // offered (the combo lists the project's classic and resnet18 models).
  bool setModelName(const QString& name);
  QComboBox* modelChoice() const { return m_modelChoice; }

  // Every exemplar edit (add, remove, move, reorder, weight, negative, the search's settings) is
  // one command here: undo puts the search back as it was (core snapshotSearch / restoreSearch), for
  // the session. Successive settings edits (a spin box stepping) merge into one.
  QUndoStack* undoStack() const { return m_undo; }
  ExemplarModel* model() const { return m_model; }
  QTableView* table() const { return m_table; }
  QString lastError() const { return m_lastError; }
  // The boxes of the exemplars (for the preview's frames).
  QVector<PreviewPanel::KnownBox> knownBoxes() const;
  // Re-reads the searches, settings and exemplars.
  void reload();
  // The shown search's exemplars (every stored field) and settings as text: equal texts, same search.
  QString stateSignature() const;
  // The name of the model the shown search's settings resolve to ("" = the clustering's resolved),
  // as of the last reload: a re-clustering elsewhere changes it without changing the settings.
  QString resolvedModel() const { return m_resolvedModel; }

 Q_SIGNALS:
  void exemplarsChanged();
  void searchChanged(const QString& search, double holdSeconds);
  void statusMessage(const QString& message);

 private:
  bool run(const QString& what, const std::function<void()>& edit, bool settingsEdit = false);
  friend class ExemplarEditCommand;
  // Undo / redo: puts `snapshot` back and shows its search. False (and says why) when refused.
  bool restoreSnapshot(const SearchSnapshot& snapshot, const QString& what, bool undo);
  void fillSearches();
  void showSettings();
  // The combo from the clustering's model (nullptr: its lookup failed, `failure` says why).
  void fillModels(const SearchModel* clusteringModel, const QString& failure);
  void saveSettings();
  int currentRow() const;

  Project* m_project = nullptr;
  QString m_search = QStringLiteral("default");
  SearchSettings m_settings;
  QString m_lastError;
  ExemplarModel* m_model;
  QTableView* m_table;
  QComboBox* m_searches;
  QPushButton* m_newSearch;
  QComboBox* m_rankRule;
  QDoubleSpinBox* m_gain;
  QComboBox* m_fit;
  QComboBox* m_centre;
  QDoubleSpinBox* m_hold;
  QComboBox* m_modelChoice;  // "" = the clustering's model, else a model's name
  QLabel* m_modelLabel;      // why the chosen model cannot be used (hidden when it can)
  QString m_resolvedModel;   // the model's name the settings resolve to (resolvedModel())
  bool m_settingsRead = false;  // the last reload read the search's settings (else they are defaults)
  QLabel* m_summary;
  QPushButton* m_up;
  QPushButton* m_down;
  QPushButton* m_remove;
  bool m_filling = false;
  QUndoStack* m_undo = nullptr;
};

}  // namespace reef::ui
