// Scale benchmark of the merge workbench on a generated survey-sized project:
//   bench_workbench PROJECT.reef [--sequences N] [--clusters K]
// Generates PROJECT.reef (reefsearch synth-project) when it does not exist, then measures, with the
// real widgets under QT_QPA_PLATFORM=offscreen: opening (project + models + undo stack + assistant),
// each kind of edit including its commit (merge, move, assign, review, split, undo, redo), peak
// and current RSS, the merge queue (the first Q loads the assistant; later Q and A) and a page of
// class suggestions, and scrolling the overview (the longest frame while thumbnails stream in).
// Then the dense grid: the smallest tiles (40 px) in a 1600x1000 window, every thumbnail loaded,
// scrolled by one wheel step (three rows of tiles) at a time; the frame time against a bare
// QListView (icon mode, the same item count, tile size and pixmap size, the default delegate) in the
// same run, and the frames per second both reach (goal 60).
// Goals (issue "merge workbench"): open <= 2 s, any edit <= 50 ms, RSS <= 1.5 GB, no stalls.

#include <QApplication>
#include <QElapsedTimer>
#include <QFileInfo>
#include <QItemSelectionModel>
#include <QListView>
#include <QScrollBar>
#include <QSortFilterProxyModel>
#include <QStandardItemModel>
#include <QThread>
#include <QUndoStack>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "core/project/synth_project.h"
#include "core/util/job.h"
#include "ui/cluster_models.h"
#include "ui/thumbnail_loader.h"
#include "ui/project_session.h"
#include "ui/workbench.h"

using namespace reef;
using namespace reef::ui;

namespace {
long rssKb(const char* key) {
  std::ifstream in("/proc/self/status");
  std::string k;
  long v = 0;
  while (in >> k) {
    if (k == key) {
      in >> v;
      return v;
    }
    std::getline(in, k);
  }
  return 0;
}

void select(Workbench& w, const std::vector<int>& rows) {
  QItemSelection sel;
  for (int r : rows) {
    QModelIndex i = w.clusterProxy()->index(r, 0);
    sel.select(i, i);
  }
  w.clusterView()->selectionModel()->setCurrentIndex(w.clusterProxy()->index(rows[0], 0), QItemSelectionModel::NoUpdate);
  w.clusterView()->selectionModel()->select(sel, QItemSelectionModel::ClearAndSelect);
}

struct Timing {
  std::vector<double> ms;
  void add(double v) { ms.push_back(v); }
  double max() const { return ms.empty() ? 0 : *std::max_element(ms.begin(), ms.end()); }
  double quantile(double q) const {
    if (ms.empty()) return 0;
    auto v = ms;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
  }
  double median() const { return quantile(0.5); }
};

// Tiles whose rectangle meets the viewport.
int visibleTiles(QListView* view) {
  int n = 0;
  const QRect vp = view->viewport()->rect();
  for (int r = 0; r < view->model()->rowCount(); ++r)
    if (view->visualRect(view->model()->index(r, 0)).intersects(vp)) ++n;
  return n;
}

// Scrolls `view` from the top by `step` pixels a frame, repainting each, `frames` times (wrapping
// at the end); the paint + event time of each frame.
Timing scrollFrames(QApplication& app, QListView* view, int step, int frames) {
  Timing t;
  QScrollBar* bar = view->verticalScrollBar();
  bar->setValue(0);
  app.processEvents();
  QElapsedTimer clock;
  for (int f = 0; f < frames; ++f) {
    clock.start();
    bar->setValue(bar->value() + step >= bar->maximum() ? 0 : bar->value() + step);
    view->viewport()->repaint();
    app.processEvents();
    t.add(clock.nsecsElapsed() / 1e6);
  }
  return t;
}
}  // namespace

int main(int argc, char** argv) {
  qputenv("QT_QPA_PLATFORM", qgetenv("QT_QPA_PLATFORM").isEmpty() ? QByteArray("offscreen") : qgetenv("QT_QPA_PLATFORM"));
  QApplication app(argc, argv);
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_workbench PROJECT.reef [--sequences N] [--clusters K]\n");
    return 2;
  }
  std::string path = argv[1];
  std::int64_t n = 100000;
  int k = 1000;
  for (int i = 2; i + 1 < argc; i += 2) {
    std::string a = argv[i];
    if (a == "--sequences") n = std::stoll(argv[i + 1]);
    if (a == "--clusters") k = std::stoi(argv[i + 1]);
  }
  if (!QFileInfo::exists(QString::fromStdString(path))) {
    QElapsedTimer g;
    g.start();
    SilentJobContext ctx;
    SynthProjectOptions o;
    o.sequences = n;
    o.clusters = k;
    generateProject(path, o, ctx);
    std::printf("generated %lld sequences / %d clusters in %.1f s\n", static_cast<long long>(n), k, g.elapsed() / 1000.0);
  }
  // Every run edits a fresh copy of the generated project, so runs are comparable.
  const std::string run = path + ".run.reef";
  for (const char* suffix : {"", "-wal", "-shm"}) std::remove((run + suffix).c_str());
  {
    std::ifstream src(path, std::ios::binary);
    std::ofstream dst(run, std::ios::binary);
    dst << src.rdbuf();
  }
  path = run;
  long rssBefore = rssKb("VmRSS:");

  ProjectSession session;
  Workbench w(&session);
  w.resize(1400, 900);
  w.show();
  QElapsedTimer t;
  t.start();
  if (!session.open(QString::fromStdString(path)) || !w.hasClustering()) {
    const QString why = session.isOpen() ? w.lastError() : session.lastError();
    std::fprintf(stderr, "cannot open: %s\n", why.toStdString().c_str());
    return 1;
  }
  double openMs = t.nsecsElapsed() / 1e6;
  app.processEvents();
  int clusters = w.clusterModel()->rowCount();
  n = 0;  // what the project holds (an existing file may differ from --sequences)
  for (int r = 0; r < clusters; ++r) n += w.clusterModel()->index(r, 0).data(SizeRole).toLongLong();

  Timing merge, mergeLargest, move, assign, review, split, undo, redo, select1;
  w.createClass("coral");
  for (int i = 0; i < 20; ++i) {
    t.restart();
    select(w, {i % 50});
    app.processEvents();
    select1.add(t.nsecsElapsed() / 1e6);

    // A typical pair: two mid-sized clusters (sizes around the median).
    const int mid = clusters / 2;
    select(w, {mid + 2 * i, mid + 2 * i + 1});
    t.restart();
    w.mergeSelected();
    merge.add(t.nsecsElapsed() / 1e6);

    select(w, {2});
    app.processEvents();
    QItemSelection sel;
    sel.select(w.sequenceModel()->index(0), w.sequenceModel()->index(std::min(4, w.sequenceModel()->rowCount() - 1)));
    w.sequenceView()->selectionModel()->select(sel, QItemSelectionModel::ClearAndSelect);
    t.restart();
    w.moveSelectedSequencesToNewCluster();
    move.add(t.nsecsElapsed() / 1e6);

    select(w, {3, 4, 5});
    t.restart();
    w.assignSelected(i % 2 == 0 ? 0 : -1);
    assign.add(t.nsecsElapsed() / 1e6);

    t.restart();
    w.toggleReviewedSelected();
    review.add(t.nsecsElapsed() / 1e6);

    select(w, {6});
    t.restart();
    w.splitSelected(2, false);
    split.add(t.nsecsElapsed() / 1e6);

    t.restart();
    w.undoStack()->undo();
    undo.add(t.nsecsElapsed() / 1e6);
    t.restart();
    w.undoStack()->redo();
    redo.add(t.nsecsElapsed() / 1e6);
  }

  // The worst case: the two largest clusters (they grow with each round).
  for (int i = 0; i < 5; ++i) {
    select(w, {0, 1});
    t.restart();
    w.mergeSelected();
    mergeLargest.add(t.nsecsElapsed() / 1e6);
  }
  qint64 largest = w.clusterProxy()->index(0, 0).data(SizeRole).toLongLong();

  // The merge queue: the first Q loads the assistant (every member's embedding), later ones
  // search the centroids; A merges the pair. The suggestions page (G) over the unlabelled clusters.
  Timing queueFirst, queue, accept, suggest;
  t.restart();
  const bool queued = w.nextCandidate();
  queueFirst.add(t.nsecsElapsed() / 1e6);
  for (int i = 0; queued && i < 10; ++i) {
    t.restart();
    w.nextCandidate();
    queue.add(t.nsecsElapsed() / 1e6);
    t.restart();
    w.acceptCandidate();
    accept.add(t.nsecsElapsed() / 1e6);
  }
  for (int i = 0; queued && i < 3; ++i) {
    t.restart();
    w.suggestionPage(24);
    suggest.add(t.nsecsElapsed() / 1e6);
  }

  // Scrolling: page through the overview, painting each page while thumbnails stream in.
  Timing frame;
  QScrollBar* bar = w.clusterView()->verticalScrollBar();
  for (int page = 0; page < 60 && bar->value() < bar->maximum(); ++page) {
    bar->setValue(bar->value() + bar->pageStep());
    t.restart();
    w.clusterView()->viewport()->repaint();
    app.processEvents();
    frame.add(t.nsecsElapsed() / 1e6);
  }
  // The dense grid: 40 px tiles in a 1600x1000 window; every thumbnail loaded first (one pass
  // over the grid, waiting for the loader), then one wheel step (three rows) per frame.
  w.resize(1600, 1000);
  w.setTileSide(40);
  app.processEvents();
  QListView* view = w.clusterView();
  const int denseTiles = visibleTiles(view);
  {
    QScrollBar* bar = view->verticalScrollBar();
    QElapsedTimer warm;
    warm.start();
    for (int v = 0;; v += bar->pageStep()) {
      bar->setValue(std::min(v, bar->maximum()));
      view->viewport()->repaint();
      app.processEvents();
      while (w.thumbnails()->pending() > 0 && warm.elapsed() < 600000) {
        app.processEvents();
        QThread::msleep(2);
      }
      if (bar->value() >= bar->maximum()) break;
    }
  }
  const int rowStep = view->gridSize().height() > 0 ? view->gridSize().height() : view->sizeHintForRow(0);
  const Timing dense = scrollFrames(app, view, 3 * std::max(rowStep, 1), 300);
  // The reference: a bare QListView with the same count, grid and icon size, and a pixmap per item.
  QStandardItemModel bareModel;
  {
    QPixmap pm(view->iconSize().isValid() && !view->iconSize().isEmpty() ? view->iconSize() : QSize(40, 40));
    pm.fill(QColor(40, 120, 160));
    for (int r = 0; r < view->model()->rowCount(); ++r) {
      auto* item = new QStandardItem(QIcon(pm), QStringLiteral("#%1 · %2").arg(r).arg(r * 7 % 500));
      bareModel.appendRow(item);
    }
  }
  QListView bare;
  bare.setViewMode(QListView::IconMode);
  bare.setResizeMode(QListView::Adjust);
  bare.setUniformItemSizes(true);
  bare.setMovement(QListView::Static);
  bare.setGridSize(view->gridSize());
  bare.setIconSize(view->iconSize());
  bare.setModel(&bareModel);
  bare.resize(view->viewport()->size());
  bare.show();
  app.processEvents();
  const int bareTiles = visibleTiles(&bare);
  const int bareStep = bare.gridSize().height() > 0 ? bare.gridSize().height() : bare.sizeHintForRow(0);
  const Timing bareFrames = scrollFrames(app, &bare, 3 * std::max(bareStep, 1), 300);

  long rss = rssKb("VmRSS:"), hwm = rssKb("VmHWM:");
  std::printf("{\n  \"sequences\": %lld, \"clusters\": %d,\n  \"open_ms\": %.1f,\n", static_cast<long long>(n), clusters, openMs);
  auto line = [](const char* name, const Timing& x) {
    std::printf("  \"%s_ms\": {\"median\": %.2f, \"max\": %.2f},\n", name, x.median(), x.max());
  };
  line("select", select1);
  line("merge", merge);
  line("merge_largest", mergeLargest);
  std::printf("  \"largest_cluster_after\": %lld,\n", static_cast<long long>(largest));
  line("move", move);
  line("assign", assign);
  line("review", review);
  line("split", split);
  line("undo", undo);
  line("redo", redo);
  line("queue_first", queueFirst);
  line("queue_next", queue);
  line("queue_accept", accept);
  line("suggestion_page", suggest);
  line("scroll_frame", frame);
  std::printf("  \"dense_grid\": {\"tile_side\": %d, \"visible_tiles\": %d, \"frame_ms_median\": %.2f, \"frame_ms_p95\": %.2f, "
              "\"fps_median\": %.0f, \"fps_p95\": %.0f},\n",
              w.tileSide(), denseTiles, dense.median(), dense.quantile(0.95), 1000.0 / std::max(dense.median(), 1e-3),
              1000.0 / std::max(dense.quantile(0.95), 1e-3));
  std::printf("  \"bare_qlistview\": {\"visible_tiles\": %d, \"frame_ms_median\": %.2f, \"frame_ms_p95\": %.2f, \"fps_median\": %.0f},\n",
              bareTiles, bareFrames.median(), bareFrames.quantile(0.95), 1000.0 / std::max(bareFrames.median(), 1e-3));
  std::printf("  \"dense_vs_bare_frame_ratio\": %.2f,\n", dense.median() / std::max(bareFrames.median(), 1e-6));
  std::printf("  \"thumbnail_cache_mb\": %.1f,\n", w.thumbnails()->cachedBytes() / 1048576.0);
  std::printf("  \"rss_mb\": %.1f, \"peak_rss_mb\": %.1f, \"rss_before_open_mb\": %.1f,\n", rss / 1024.0, hwm / 1024.0,
              rssBefore / 1024.0);
  std::printf("  \"last_error\": \"%s\"\n}\n", w.lastError().toStdString().c_str());
  return 0;
}
