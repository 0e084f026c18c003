// Helpers shared by the QtTests of tests/ui: the start of a test case (a synthetic video, a clustered
// template project and fresh copies of it), showing a window so that it takes keyboard shortcuts, and
// selecting rows of a view. Header-only; the failures of QVERIFY inside them are reported as usual.
#pragma once

#include <QAbstractItemModel>
#include <QElapsedTimer>
#include <QAbstractItemView>
#include <QApplication>
#include <QFile>
#include <QItemSelection>
#include <QItemSelectionModel>
#include <QSettings>
#include <QStandardPaths>
#include <QString>
#include <QVector>
#include <QWidget>
#include <QtTest>

#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/project/curation.h"
#include "core/project/import.h"
#include "core/project/project.h"
#include "core/synth/synth.h"
#include "core/util/job.h"
#include "core/util/json.h"
#include "ui/preview_view.h"

namespace reef::test {

// Puts the standard paths in test mode, clears the settings left by earlier runs and writes a synthetic
// 320x240 dataset of `frames` frames under <dir>/synth; returns the path of its video.
inline QString startUiTestCase(const QString& dir, int frames) {
  QStandardPaths::setTestModeEnabled(true);
  QSettings().clear();
  SynthOptions o;
  o.frames = frames;
  o.width = 320;
  o.height = 240;
  SilentJobContext ctx;
  writeSynthDataset(o, (dir + "/synth").toStdString(), ctx);
  return dir + "/synth/reef.avi";
}

// Creates a project at `path` with `video` imported and its sequences put round-robin into `clusters`
// clusters (sequence i, counted from 1, in cluster i % clusters); checks there are at least
// `minSequences` sequences.
inline void writeClusteredProject(const QString& path, const QString& video, int clusters, std::size_t minSequences) {
  SilentJobContext ctx;
  auto p = Project::create(path.toStdString());
  importSource(*p, video.toStdString(), ImportOptions{}, ctx);
  std::vector<std::int64_t> seqs;
  std::vector<int> labels;
  auto& q = p->db().prepare("SELECT id FROM sequences ORDER BY id");
  while (q.step()) {
    seqs.push_back(q.int64(0));
    labels.push_back(static_cast<int>(seqs.size() % static_cast<std::size_t>(clusters)));
  }
  q.reset();
  QVERIFY(seqs.size() >= minSequences);
  saveClustering(*p, 0, Json::object(), seqs, labels, {});
  p->db().exec("PRAGMA wal_checkpoint(TRUNCATE)");
}

// A fresh copy of `templ` as <dir>/p<n>.reef, n counting up from 1 through `counter`.
inline QString copyProject(const QString& dir, const QString& templ, int& counter) {
  QString path = dir + QStringLiteral("/p%1.reef").arg(++counter);
  QFile::copy(templ, path);
  return path;
}

// Shows `w` and waits until it is the active window: keyboard shortcuts need one.
inline void showActive(QWidget& w) {
  w.show();
  QApplication::setActiveWindow(&w);
  w.activateWindow();
  QVERIFY(QTest::qWaitForWindowActive(&w));
}

// Selects `rows` (column 0 of `model`, the model shown by `view`) and makes the first one current.
inline void selectRows(QAbstractItemView* view, const QAbstractItemModel* model, const QVector<int>& rows) {
  QItemSelection sel;
  for (int r : rows) {
    QModelIndex i = model->index(r, 0);
    sel.select(i, i);
  }
  view->selectionModel()->setCurrentIndex(model->index(rows[0], 0), QItemSelectionModel::NoUpdate);
  view->selectionModel()->select(sel, QItemSelectionModel::ClearAndSelect);
}

// Waits until the preview has shown a result for `frame` (-1: any) computed after `since` results.
inline bool waitPreviewResult(ui::PreviewPanel* p, quint64 since, qint64 frame = -1, int timeoutMs = 30000) {
  QElapsedTimer t;
  t.start();
  while (t.elapsed() < timeoutMs) {
    QCoreApplication::processEvents(QEventLoop::AllEvents, 20);
    if (p->resultsReceived() > since && p->idle() && (frame < 0 || p->lastResult().frameIndex == frame)) return true;
    QTest::qWait(10);
  }
  return false;
}

}  // namespace reef::test
