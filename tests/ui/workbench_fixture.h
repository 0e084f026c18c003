#pragma once
// What the workbench's QtTests share (workbench_test, workbench_view_test): a template project
// with tracked sequences clustered into 8, fresh copies of it, and the small helpers the tests
// drive the workbench with.

#include <QTemporaryDir>
#include <QVector>
#include <QWidget>
#include <QtTest>

#include <string>

#include "core/project/cluster_service.h"
#include "core/project/embed_service.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/job.h"
#include "tests/common/ui_fixture.h"
#include "ui/project_session.h"
#include "ui/workbench.h"

namespace reef::test {

class WorkbenchFixture : public QObject {
 protected:
  // initTestCase of each test: the template project.
  void setUp() {
    QVERIFY(m_dir.isValid());
    const QString video = test::startUiTestCase(m_dir.path(), 30);
    m_template = m_dir.path() + "/template.reef";
    test::writeClusteredProject(m_template, video, 8, 16);
  }

  QTemporaryDir m_dir;
  QString m_template;
  int m_counter = 0;

  // A fresh copy of a project with tracked sequences clustered into 8 clusters.
  QString freshProject() { return test::copyProject(m_dir.path(), m_template, m_counter); }

  // Opens `path` in the workbench's session: true when it opened and the workbench shows a clustering.
  static bool openIn(ui::Workbench& w, const QString& path) { return w.session()->open(path) && w.hasClustering(); }

  static qint64 count(const QString& path, const std::string& sql) {
    Database db(path.toStdString(), OpenMode::ReadOnly);
    return db.queryInt(sql);
  }

  // The classic backend's embeddings and a clustering into k (for what needs embeddings: splits,
  // suggestions, the merge queue).
  static void embedAndCluster(const QString& path, int k) {
    auto p = Project::open(path.toStdString(), OpenMode::ReadWrite);
    SilentJobContext ctx;
    embedSequences(*p, EmbedOptions{}, ctx);
    ClusterOptions co;
    co.clusters = k;
    clusterProject(*p, co, ctx);
  }

  // Keyboard shortcuts need an active window.
  static void show(QWidget& w) { test::showActive(w); }

  static void select(ui::Workbench& w, const QVector<int>& proxyRows) { test::selectRows(w.clusterView(), w.clusterProxy(), proxyRows); }

};

}  // namespace reef::test
