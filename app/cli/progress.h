#pragma once
// Progress of a job on the terminal: a redrawn bar with percentage and ETA when stderr is a
// terminal, plain lines (at most one a second) otherwise. Ctrl-C (SIGINT) cancels the job that is
// registered with installInterruptHandler(); a second Ctrl-C ends the program at once.

#include <chrono>
#include <string>

#include "core/util/job.h"

namespace reef::cli {

class TerminalProgress : public JobContext {
 public:
  explicit TerminalProgress(bool quiet = false);
  ~TerminalProgress() override;
  void report(std::int64_t done, std::int64_t total, const std::string& text) override;
  void note(const std::string& text) override;
  // Ends the bar line (call before printing results).
  void finish();

 private:
  bool m_tty;
  bool m_quiet;
  bool m_open = false;
  std::chrono::steady_clock::time_point m_start, m_last;
  std::string m_lastText;
};

// Routes SIGINT to ctx.cancel() while ctx is alive (pass nullptr to detach).
void installInterruptHandler(JobContext* ctx);

}  // namespace reef::cli
