#pragma once
// Run log: messages go to the terminal (stderr) and, once a run folder exists, to its log file.
#include <fstream>
#include <mutex>
#include <string>

namespace granulate {

class Log {
 public:
  static Log& get();
  /// Throws IoError when the file cannot be opened for writing.
  void open_file(const std::string& path, bool append);
  void close_file();
  void set_quiet(bool q) { quiet_ = q; }
  void info(const std::string& msg);
  void warn(const std::string& msg);
  void error(const std::string& msg);
  /// Progress line: overwritten in place on a terminal, written to the log file as is.
  void progress(const std::string& msg);
  int warnings() const { return warnings_; }

 private:
  void write(const std::string& prefix, const std::string& msg, bool to_terminal);
  void check_file();
  std::string path_;
  bool file_failed_ = false;
  std::mutex mu_;
  std::ofstream file_;
  bool quiet_ = false;
  bool progress_open_ = false;
  int warnings_ = 0;
};

}  // namespace granulate
