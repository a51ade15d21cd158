#pragma once
// Running the `granulate` program from tests: spawn with output to a log file, wait, read files back, and
// hold a run at a known point (GRANULATE_TEST_HOLD_AT) so that a signal arrives deterministically.
#include <gtest/gtest.h>
#include <H5Cpp.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "tmpdir.hpp"

extern char** environ;

namespace granulate::test {

inline const std::string kBin = GRANULATE_BINARY;

inline std::string cli_dir(const std::string& name) {
  const std::string d = temp_dir() + "/cli_" + name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

inline std::string write_file(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
  return path;
}

inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/// Starts the program with `args`; stdout and stderr go to `log`. `env` entries ("NAME=value") are added
/// to the environment (replacing NAME if set), and an entry "-NAME" removes NAME from it;
/// `file_size_limit` > 0 caps every file the child writes (RLIMIT_FSIZE, SIGXFSZ ignored): a full disk as
/// the program sees it (writes fail with EFBIG).
inline pid_t spawn_program(const std::vector<std::string>& args, const std::string& log, const std::vector<std::string>& env = {},
                           long file_size_limit = 0) {
  std::vector<std::string> envs;
  for (char** e = environ; *e; ++e) envs.emplace_back(*e);
  for (const auto& e : env) {  // (an entry replaces the variable of that name)
    const bool unset = !e.empty() && e[0] == '-';
    const std::string name = unset ? e.substr(1) + "=" : e.substr(0, e.find('=') + 1);
    std::erase_if(envs, [&](const std::string& x) { return x.compare(0, name.size(), name) == 0; });
    if (!unset) envs.push_back(e);
  }
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    if (file_size_limit > 0) {
      signal(SIGXFSZ, SIG_IGN);
      rlimit rl{rlim_t(file_size_limit), rlim_t(file_size_limit)};
      setrlimit(RLIMIT_FSIZE, &rl);
    }
    std::vector<char*> argv, envp;
    argv.push_back(const_cast<char*>(kBin.c_str()));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    for (auto& e : envs) envp.push_back(e.data());
    envp.push_back(nullptr);
    execve(kBin.c_str(), argv.data(), envp.data());
    _exit(127);
  }
  return pid;
}

inline int wait_exit(pid_t pid) {
  int st = 0;
  waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

inline int run_program(const std::vector<std::string>& args, const std::string& log, const std::vector<std::string>& env = {},
                       long file_size_limit = 0) {
  return wait_exit(spawn_program(args, log, env, file_size_limit));
}

/// Runs the program held at its n-th hold point (a DEM step, a PBM right-hand side), sends `sig` once it
/// holds, and returns the exit code. Waits on the hold file (a condition), never on a duration; gives up
/// only if the program exits first.
inline int run_and_signal(const std::vector<std::string>& args, const std::string& log, long at, int sig) {
  const std::string hold = log + ".hold";
  std::filesystem::remove(hold);
  const pid_t pid = spawn_program(args, log, {"GRANULATE_TEST_HOLD_AT=" + std::to_string(at), "GRANULATE_TEST_HOLD_FILE=" + hold});
  int st = 0;
  while (!std::filesystem::exists(hold)) {
    if (waitpid(pid, &st, WNOHANG) == pid) return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);  // exited before holding
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  kill(pid, sig);
  return wait_exit(pid);
}

/// Grains falling into a 5 x 5 cm box (floor and four side walls) onto each other: the small DEM scene of
/// the command-line tests. `extra_output` lines go into the output section (e.g. "  progress_interval: 0.01\n").
inline std::string box_scene(const std::string& end_time, int count, const std::string& interval, const std::string& extra_output = "") {
  return "simulation:\n  end_time: " + end_time +
         "\n  timestep: 2.0e-5\n  seed: 5\nmaterials:\n  - name: grain\n    shear_modulus: 1.0e6\n    radius: 0.002\nwalls:\n"
         "  - plane: {point: [0, 0, 0], normal: [0, 0, 1]}\n  - plane: {point: [0, 0, 0], normal: [1, 0, 0]}\n"
         "  - plane: {point: [0.05, 0, 0], normal: [-1, 0, 0]}\n  - plane: {point: [0, 0, 0], normal: [0, 1, 0]}\n"
         "  - plane: {point: [0, 0.05, 0], normal: [0, -1, 0]}\nparticles:\n  insert:\n    - material: grain\n      count: " +
         std::to_string(count) + "\n      region: {box: {min: [0, 0, 0.0], max: [0.05, 0.05, 0.08]}}\noutput:\n  interval: " + interval + "\n" +
         extra_output;
}

inline hsize_t h5_rows(const std::string& h5, const std::string& ds = "/timeseries/time") {
  H5::H5File f(h5, H5F_ACC_RDONLY);
  hsize_t n = 0;
  f.openDataSet(ds).getSpace().getSimpleExtentDims(&n);
  return n;
}

/// A text attribute of an HDF5 file's root group.
inline std::string h5_text_attr(const std::string& h5, const char* name) {
  H5::H5File f(h5, H5F_ACC_RDONLY);
  H5::Attribute a = f.openAttribute(name);
  std::string s;
  a.read(a.getStrType(), s);
  return s;
}
inline std::string h5_status(const std::string& h5) { return h5_text_attr(h5, "status"); }

}  // namespace granulate::test
