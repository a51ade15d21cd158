#pragma once
// The program's error classes and its one mapping from errors to exit codes, shared by every command
// (README, "Exit codes"): 0 done, 1 internal error (a bug: please report), 2 bad configuration or input,
// 3 unstable run or solver failure, 4 I/O error (file system, disk full, HDF5), 130 interrupted.
#include <stdexcept>
#include <string>

namespace granulate {

/// Bad input that is not a configuration key (a command-line argument, an existing run folder): exit 2.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A file or folder that cannot be created, written or read: exit 4.
class IoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace exit_code {
constexpr int kDone = 0, kInternal = 1, kInput = 2, kUnstable = 3, kIo = 4, kInterrupted = 130;
}

/// Classifies the exception in flight (call inside a catch block): writes a message to the log and returns
/// the exit code. `context` (e.g. the config file) prefixes messages that do not name their file.
int report_exception(const std::string& context);

/// Cuts a value shown in a message to at most `max` characters ("... (1048576 characters)").
std::string clip(const std::string& value, std::size_t max = 200);

}  // namespace granulate
