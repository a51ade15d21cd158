#include "granulate/log.hpp"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <iostream>

#include "granulate/errors.hpp"

namespace granulate {

Log& Log::get() {
  static Log log;
  return log;
}

void Log::open_file(const std::string& path, bool append) {
  std::lock_guard<std::mutex> lock(mu_);
  file_.close();
  file_.clear();
  file_.open(path, append ? std::ios::app : std::ios::trunc);
  if (!file_) throw IoError(path + ": cannot open the log file for writing");
  path_ = path;
  file_failed_ = false;
}

void Log::check_file() {
  // A log line that could not be written (disk full, file system gone) is said once on the terminal.
  if (file_.is_open() && !file_ && !file_failed_) {
    file_failed_ = true;
    std::cerr << "warning: cannot write " << path_ << " any more (disk full?); messages go to the terminal only" << std::endl;
  }
}

void Log::close_file() {
  std::lock_guard<std::mutex> lock(mu_);
  file_.close();
}

static std::string stamp() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", std::localtime(&t));
  return buf;
}

void Log::write(const std::string& prefix, const std::string& msg, bool to_terminal) {
  std::lock_guard<std::mutex> lock(mu_);
  if (to_terminal) {
    if (progress_open_) { std::cerr << "\n"; progress_open_ = false; }
    std::cerr << prefix << msg << std::endl;
  }
  if (file_.is_open() && !file_failed_) {
    file_ << stamp() << " " << prefix << msg << std::endl;
    check_file();
  }
}

void Log::info(const std::string& msg) { write("", msg, !quiet_); }
void Log::warn(const std::string& msg) {
  ++warnings_;
  write("warning: ", msg, true);
}
void Log::error(const std::string& msg) { write("error: ", msg, true); }

void Log::progress(const std::string& msg) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!quiet_) {
    if (isatty(STDERR_FILENO)) {
      std::cerr << "\r" << msg << "\033[K" << std::flush;
      progress_open_ = true;
    } else {
      std::cerr << msg << std::endl;
    }
  }
  if (file_.is_open() && !file_failed_) {
    file_ << stamp() << " " << msg << std::endl;
    check_file();
  }
}

}  // namespace granulate
