#include "app/cli/progress.h"

#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>

namespace reef::cli {

namespace {
std::atomic<JobContext*> g_job{nullptr};

void onInterrupt(int) {
  JobContext* job = g_job.load();
  if (job && !job->cancelled()) {
    job->cancel();
    const char msg[] = "\ninterrupted: cancelling (press Ctrl-C again to quit at once)\n";
    ssize_t ignored = ::write(2, msg, sizeof msg - 1);
    (void)ignored;
  } else {
    std::signal(SIGINT, SIG_DFL);
    std::raise(SIGINT);
  }
}

std::string clock(double seconds) {
  if (seconds < 0 || seconds > 99 * 3600) return "--:--";
  int s = static_cast<int>(seconds + 0.5);
  char buf[32];
  if (s >= 3600) std::snprintf(buf, sizeof buf, "%d:%02d:%02d", s / 3600, (s / 60) % 60, s % 60);
  else std::snprintf(buf, sizeof buf, "%d:%02d", s / 60, s % 60);
  return buf;
}
}  // namespace

void installInterruptHandler(JobContext* ctx) {
  g_job.store(ctx);
  std::signal(SIGINT, ctx ? onInterrupt : SIG_DFL);
}

TerminalProgress::TerminalProgress(bool quiet)
    : m_tty(::isatty(2) != 0), m_quiet(quiet), m_start(std::chrono::steady_clock::now()), m_last(m_start) {
  installInterruptHandler(this);
}

TerminalProgress::~TerminalProgress() {
  finish();
  installInterruptHandler(nullptr);
}

void TerminalProgress::report(std::int64_t done, std::int64_t total, const std::string& text) {
  if (m_quiet) return;
  auto now = std::chrono::steady_clock::now();
  double sinceLast = std::chrono::duration<double>(now - m_last).count();
  bool last = total > 0 && done >= total;
  if (m_tty ? (sinceLast < 0.1 && !last && text == m_lastText)
            : (sinceLast < 1.0 && !last && text == m_lastText))
    return;
  m_last = now;
  m_lastText = text;
  double elapsed = std::chrono::duration<double>(now - m_start).count();
  std::string line;
  char buf[256];
  if (total > 0) {
    double f = std::min(1.0, static_cast<double>(done) / static_cast<double>(total));
    double eta = f > 0 ? elapsed * (1 - f) / f : -1;
    if (m_tty) {
      const int width = 28;
      int fill = static_cast<int>(f * width);
      std::string bar(static_cast<size_t>(fill), '#');
      bar.append(static_cast<size_t>(width - fill), '.');
      std::snprintf(buf, sizeof buf, "\r[%s] %3d%% %lld/%lld %s ETA %s  ", bar.c_str(), static_cast<int>(f * 100),
                    static_cast<long long>(done), static_cast<long long>(total), text.c_str(), clock(eta).c_str());
    } else {
      std::snprintf(buf, sizeof buf, "%s: %lld/%lld (%d%%) elapsed %s ETA %s\n", text.c_str(),
                    static_cast<long long>(done), static_cast<long long>(total), static_cast<int>(f * 100),
                    clock(elapsed).c_str(), clock(eta).c_str());
    }
  } else {
    std::snprintf(buf, sizeof buf, m_tty ? "\r%s: %lld  elapsed %s  " : "%s: %lld elapsed %s\n", text.c_str(),
                  static_cast<long long>(done), clock(elapsed).c_str());
  }
  std::fputs(buf, stderr);
  m_open = m_tty;
}

void TerminalProgress::note(const std::string& text) {
  if (m_open) std::fputs("\n", stderr);
  m_open = false;
  std::fprintf(stderr, "%s\n", text.c_str());
}

void TerminalProgress::finish() {
  if (m_open) std::fputs("\n", stderr);
  m_open = false;
}

}  // namespace reef::cli
