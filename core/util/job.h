#pragma once
// Long work: a job is a plain function of a JobContext. The context receives progress
// (done, total, text) and answers whether the user asked to cancel. The CLI renders progress as a
// terminal bar, the GUI forwards it from a worker thread to a progress widget. Implementations must
// be thread-safe: report() and cancelled() may be called from the worker while cancel() is called
// from another thread.

#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>

#include "core/util/error.h"
#include "core/util/json.h"

namespace reef {

class JobContext {
 public:
  virtual ~JobContext() = default;

  // Reports that `done` of `total` units are finished (total 0 = unknown). Cheap; may be called often.
  virtual void report(std::int64_t done, std::int64_t total, const std::string& text) = 0;
  // A line of information for the user (not progress): "skipping x", "loaded weights".
  virtual void note(const std::string& text) { (void)text; }
  // A typed progress event for a front end that draws it (e.g. kind "train": core/train's
  // TrainEvent::toJson). The text of report() and note() stays what people read.
  virtual void event(const std::string& kind, const Json& payload) {
    (void)kind;
    (void)payload;
  }

  bool cancelled() const { return m_cancel.load(std::memory_order_relaxed); }
  void cancel() { m_cancel.store(true, std::memory_order_relaxed); }
  // Throws reef::Cancelled when cancel() was called.
  void checkCancelled() const {
    if (cancelled()) throw Cancelled();
  }

 private:
  std::atomic<bool> m_cancel{false};
};

// A context that ignores progress: for tests and nested calls.
class SilentJobContext : public JobContext {
 public:
  void report(std::int64_t, std::int64_t, const std::string&) override {}
};

// A context that forwards to callbacks (used by the GUI's worker and by tests that record progress).
class CallbackJobContext : public JobContext {
 public:
  using ReportFn = std::function<void(std::int64_t, std::int64_t, const std::string&)>;
  using NoteFn = std::function<void(const std::string&)>;
  using EventFn = std::function<void(const std::string&, const Json&)>;
  CallbackJobContext(ReportFn report, NoteFn note = {}, EventFn event = {})
      : m_report(std::move(report)), m_note(std::move(note)), m_event(std::move(event)) {}
  void report(std::int64_t done, std::int64_t total, const std::string& text) override {
    if (m_report) m_report(done, total, text);
  }
  void note(const std::string& text) override {
    if (m_note) m_note(text);
  }
  void event(const std::string& kind, const Json& payload) override {
    if (m_event) m_event(kind, payload);
  }

 private:
  ReportFn m_report;
  NoteFn m_note;
  EventFn m_event;
};

}  // namespace reef
