// The training dialog while and after it runs: progress, notes, the live curve from the run's
// typed events, a run's stored curve, the end of the job and the report of the new model
// (ui/train_dialog.h; the form and the checks are train_dialog.cpp).

#include "ui/train_dialog.h"

#include <QLabel>
#include <QPlainTextEdit>
#include <QProgressBar>
#include <QPushButton>
#include <QSpinBox>
#include <QTextBrowser>

#include <cmath>

#include "core/project/project.h"
#include "core/project/queries.h"
#include "core/project/train_service.h"
#include "core/util/error.h"
#include "core/util/job.h"
#include "ui/job_runner.h"
#include "ui/project_session.h"

namespace reef::ui {

namespace {

QString fewShotCell(const Json& fs, const char* where, const char* shots) {
  const Json* w = fs.find(where);
  const Json* s = w ? w->find(shots) : nullptr;
  if (!s) return QStringLiteral("–");
  const Json* sd = s->find("std");
  return QString::number((*s)["accuracy"].asDouble(), 'f', 3) +
         (sd ? QStringLiteral("&nbsp;±&nbsp;") + QString::number(sd->asDouble(), 'f', 3) : QString());  // one line
}

}  // namespace

QString TrainDialog::fewShotRows(const Json& before, const Json& after, QString* notes) {
  QString rows;
  for (const char* where : {"val_sequences", "folder"}) {
    if (!before.find(where) && !after.find(where)) continue;
    // Short row labels under a section row per side: the values (mean ± std) keep the width.
    if (QLatin1String(where) == QLatin1String("folder")) rows += tr("<tr><td colspan='3'><i>eval folder</i></td></tr>");
    // A shot count the side cannot score (eval classify refuses it) says why, once per reason.
    QStringList reasons;
    QVector<QStringList> shotsOf;
    for (const char* shots : {"1-shot", "5-shot", "10-shot"}) {
      rows += tr("<tr><td style='white-space: nowrap'>%1</td><td align='right' style='white-space: nowrap'>%2</td>"
                 "<td align='right' style='white-space: nowrap; padding-left: 8px'>%3</td></tr>")
                  .arg(QLatin1String(shots))
                  .arg(fewShotCell(before, where, shots), fewShotCell(after, where, shots));
      const std::string key = std::string(shots) + "-skipped";
      const Json* side = after.find(where) ? after.find(where) : before.find(where);
      const Json* why = side ? side->find(key) : nullptr;
      if (!why || !why->isString()) continue;
      QString reason = QString::fromStdString(why->asString());
      if (reason.startsWith(QLatin1String("classify: "))) reason.remove(0, 10);  // eval classify's prefix
      reason = reason.toHtmlEscaped();
      const int k = static_cast<int>(reasons.indexOf(reason));
      if (k < 0) {
        reasons << reason;
        shotsOf.push_back({QLatin1String(shots)});
      } else {
        shotsOf[k] << QLatin1String(shots);
      }
    }
    if (notes)
      for (int k = 0; k < reasons.size(); ++k)
        *notes += tr("<br><small>%1%2 not scored: %3</small>")
                      .arg(QLatin1String(where) == QLatin1String("folder") ? tr("Eval folder ") : QString(),
                           shotsOf[k].join(QStringLiteral(", ")), reasons[k]);
  }
  return rows;
}

void TrainDialog::onProgress(qint64 done, qint64 total, const QString& text) {
  if (!m_running) return;
  if (total > 0) {
    m_progress->setRange(0, 1000);
    m_progress->setValue(static_cast<int>(1000.0 * static_cast<double>(done) / static_cast<double>(total)));
  } else {
    m_progress->setRange(0, 0);
  }
  setStatus(text);
}

void TrainDialog::onNote(const QString& text) {
  if (!m_running) return;
  m_log->appendPlainText(text);
}

void TrainDialog::onEvent(const QString& kind, const QString& payload) {
  if (!m_running || kind != QLatin1String("train")) return;
  TrainEvent e;
  try {
    e = TrainEvent::fromJson(Json::parse(payload.toStdString(), "train event"));
  } catch (const std::exception& ex) {
    m_log->appendPlainText(tr("unreadable progress event: %1").arg(QString::fromUtf8(ex.what())));
    return;
  }
  switch (e.kind) {
    case TrainEvent::Kind::Batch: {
      // Within epoch E: the running loss, and the latest validation accuracy (that of epoch E-1;
      // epoch 0 = the starting model, evaluated before training).
      m_lastEpochSeen = e.epoch;
      m_curve->setRunningLoss(e.epoch, e.loss);
      const bool known = std::any_of(m_curve->points().begin(), m_curve->points().end(),
                                     [&](const TrainCurveView::Point& p) { return p.epoch == e.epoch - 1 && p.accuracy >= 0; });
      if (!known) m_curve->setPoint({e.epoch - 1, -1, e.valTripletAccuracy});
      break;
    }
    case TrainEvent::Kind::Checkpoint:
      m_curve->setPoint({e.epoch, e.loss, e.valTripletAccuracy});
      m_curve->setBestEpoch(e.bestEpoch);
      break;
    case TrainEvent::Kind::Resumed: loadRunCurve(e.runId); break;
  }
}

void TrainDialog::loadRunCurve(qint64 runId) {
  // A resumed run: its epochs so far are in its checkpoint (train_runs.curve).
  try {
    Project* project = &this->project();  // the session's connection
    TrainRunRow run;
    if (findTrainRun(*project, static_cast<std::int64_t>(runId), &run)) {
      for (const auto& c : run.curve.items()) {
        const Json* loss = c.find("loss");
        m_curve->setPoint({static_cast<int>(c["epoch"].asInt()), loss ? loss->asDouble() : -1.0,
                           c["val_triplet_accuracy"].asDouble()});
      }
      m_curve->setBestEpoch(run.bestEpoch);
    }
  } catch (const std::exception& e) {
    m_log->appendPlainText(tr("cannot read the run's curve: %1").arg(QString::fromUtf8(e.what())));
  }
}

void TrainDialog::onFinished(bool ok, bool cancelled, const QString& message) {
  if (!m_running) {  // another job of the shared runner ended: the runner is free again
    updateButtons();
    return;
  }
  m_running = false;
  m_curve->setRunningLoss(0, 0);  // an interrupted epoch has no point
  m_progress->setRange(0, 1000);
  if (ok) {
    m_report = std::make_unique<TrainReport>(*m_pending);
    m_progress->setValue(1000);
    showReport();
  } else if (cancelled) {
    int stored = 0;
    for (const auto& p : m_curve->points()) stored = std::max(stored, p.loss >= 0 ? p.epoch : 0);
    setStatus(stored > 0 ? tr("Cancelled. No model was stored; the checkpoint after epoch %1 is kept in the project: "
                              "Resume (or Train with the same options) continues from it.").arg(stored)
                         : tr("Cancelled before the first epoch ended. No model was stored; Resume (or Train with "
                              "the same options) starts the run from its beginning."));
  } else {
    setStatus(message.isEmpty() ? tr("The training failed.") : message, true);
  }
  m_pending.reset();
  reload();
  updateStartChoices();
  updateButtons();
  Q_EMIT trainingFinished(ok, cancelled);
}

void TrainDialog::showReport() {
  const TrainReport& r = *m_report;
  m_curve->clear();
  m_curve->setPlannedEpochs(std::max(r.epochsRun, m_epochs->value()));
  for (const auto& c : r.curve.items()) {
    const Json* loss = c.find("loss");
    m_curve->setPoint({static_cast<int>(c["epoch"].asInt()), loss ? loss->asDouble() : -1.0,
                       c["val_triplet_accuracy"].asDouble()});
  }
  m_curve->setBestEpoch(r.bestEpoch);
  setStatus(tr("Done: model %1 stored%2.").arg(QString::fromStdString(r.modelName),
                                              r.resumed ? tr(" (resumed after epoch %1)").arg(r.resumedFromEpoch)
                                                        : QString()));
  QString fewShotNotes;
  const QString fewShot = fewShotRows(r.fewShotBefore, r.fewShotAfter, &fewShotNotes);
  // Where the model goes from here: a re-clustering makes it the clustering's model, which searches
  // use by default; otherwise a search uses it once it is chosen in its Model box.
  QString reembed;
  const QString name = QString::fromStdString(r.modelName).toHtmlEscaped();
  if (!r.reembed.isNull()) {
    reembed = tr("<br>Re-embedded %1 sequences and re-clustered them into %2 clusters with it.")
                  .arg(r.reembed["embed"]["embedded"].asInt())
                  .arg(r.reembed["cluster"]["clusters"].asInt());
    const Json* inherited = r.reembed["cluster"].find("inherited");
    if (inherited && inherited->isObject() && (*inherited)["labelled_sequences"].asInt() > 0)
      reembed += tr(" In the new clustering %1 of %2 labelled sequences kept their class: %3 clusters took their "
                    "members' class (%4 of them to review), %5 labelled sequences were split off a cluster of another "
                    "class, %6 without an embedding kept in a cluster of their class.")
                     .arg((*inherited)["kept"].asInt())
                     .arg((*inherited)["labelled_sequences"].asInt())
                     .arg((*inherited)["clusters_assigned"].asInt())
                     .arg((*inherited)["clusters_to_review"].asInt())
                     .arg((*inherited)["conflicts_split_off"].asInt())
                     .arg((*inherited)["not_embedded"].asInt());
    else
      reembed += tr(" No sequence had a class yet.");
    reembed += tr(" Searches that use the clustering's model now search with %1.").arg(name);
  } else {
    reembed = tr("<br>Searches keep their model: <i>Search with this model</i> below, or choose %1 in the Model box of "
                 "the Search preview tab, searches with it (<tt>reefsearch exemplar settings PROJECT --model %1</tt>).")
                  .arg(name);
  }
  m_result->setHtml(
      tr("<b>Model %1</b> (id %2) from %3, on %4. Best epoch %5 of %6%7. %8 trainable parameters, %9 triplets/s."
         "<table cellspacing='0' cellpadding='2'><tr><th align='left'></th><th align='right'>before</th>"
         "<th align='right'>after</th></tr>"
         "<tr><td colspan='3'><i>validation side</i></td></tr>"
         "<tr><td>triplets</td><td align='right'>%10</td><td align='right'>%11</td></tr>%12</table>%13")
          .arg(QString::fromStdString(r.modelName).toHtmlEscaped())
          .arg(r.modelId)
          .arg(QString::fromStdString(r.startModel).toHtmlEscaped(), QString::fromStdString(r.device))
          .arg(r.bestEpoch)
          .arg(r.epochsRun)
          .arg((r.stoppedEarly ? tr(" (stopped early)") : QString()) +
               (r.bestEpoch == 0 ? tr(" (none beat the start: the model keeps the starting weights)")
                                 : QString()))
          .arg(r.trainableParameters)
          .arg(r.tripletsPerSecond, 0, 'f', 1)
          .arg(r.valAccuracyBefore, 0, 'f', 3)
          .arg(r.valAccuracyAfter, 0, 'f', 3)
          .arg(fewShot, fewShotNotes + reembed));
}

}  // namespace reef::ui
