// Scale benchmark of the merge workbench on a generated survey-sized project:
//   bench_workbench PROJECT.reef [--sequences N] [--clusters K]
// Generates PROJECT.reef (reefsearch synth-project) when it does not exist, then measures, with the
// real widgets under QT_QPA_PLATFORM=offscreen: opening (project + models + undo stack + assistant),
// each kind of edit including its commit (merge, move, assign, review, split, undo, redo), peak
// and current RSS, and scrolling the overview (the longest frame while thumbnails stream in).
// Goals (issue "merge workbench"): open <= 2 s, any edit <= 50 ms, RSS <= 1.5 GB, no stalls.

#include <QApplication>
#include <QElapsedTimer>
#include <QFileInfo>
#include <QItemSelectionModel>
#include <QListView>
#include <QScrollBar>
#include <QSortFilterProxyModel>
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
  double median() const {
    if (ms.empty()) return 0;
    auto v = ms;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  }
};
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

  Workbench w;
  w.resize(1400, 900);
  w.show();
  QElapsedTimer t;
  t.start();
  if (!w.setProject(QString::fromStdString(path))) {
    std::fprintf(stderr, "cannot open: %s\n", w.lastError().toStdString().c_str());
    return 1;
  }
  double openMs = t.nsecsElapsed() / 1e6;
  app.processEvents();
  int clusters = w.clusterModel()->rowCount();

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
  line("scroll_frame", frame);
  std::printf("  \"thumbnail_cache_mb\": %.1f,\n", w.thumbnails()->cachedBytes() / 1048576.0);
  std::printf("  \"rss_mb\": %.1f, \"peak_rss_mb\": %.1f, \"rss_before_open_mb\": %.1f,\n", rss / 1024.0, hwm / 1024.0,
              rssBefore / 1024.0);
  std::printf("  \"last_error\": \"%s\"\n}\n", w.lastError().toStdString().c_str());
  return 0;
}
