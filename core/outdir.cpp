#include "granulate/outdir.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <limits>
#include <system_error>

#include "granulate/errors.hpp"

namespace granulate {

namespace fs = std::filesystem;

void prepare_output_dir(const std::string& dir, const std::vector<std::string>& run_files, bool overwrite) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw IoError(dir + ": the output path exists and is not a folder (give a folder with --out)");
  fs::create_directories(dir, ec);
  if (ec) throw IoError(dir + ": cannot create the output folder (" + ec.message() + ")");
  if (::access(dir.c_str(), W_OK | X_OK) != 0) throw IoError(dir + ": the output folder is not writable");
  std::vector<std::string> present;
  for (const auto& f : run_files)
    if (fs::exists(fs::path(dir) / f, ec)) present.push_back(f);
  if (present.empty()) return;
  if (!overwrite) {
    std::string list;
    for (const auto& f : present) list += (list.empty() ? "" : ", ") + f;
    throw InputError(dir + " already holds an earlier run (" + list +
                     "); give another folder with --out, continue it with --resume, or replace it with --overwrite");
  }
  for (const auto& f : present) {
    fs::remove(fs::path(dir) / f, ec);  // unlink: a reader holding the old file keeps it intact
    if (ec) throw IoError((fs::path(dir) / f).string() + ": cannot remove the earlier file (" + ec.message() + ")");
  }
}

std::uintmax_t room_to_write(const std::string& path) {
  std::error_code ec;
  const fs::path p(path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::uintmax_t room = fs::space(dir, ec).available;
  if (ec) room = std::numeric_limits<std::uintmax_t>::max();
  rlimit rl{};
  if (getrlimit(RLIMIT_FSIZE, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY) {
    const std::uintmax_t size = fs::exists(p, ec) ? fs::file_size(p, ec) : 0;
    const std::uintmax_t lim = std::uintmax_t(rl.rlim_cur);
    room = std::min(room, lim > size ? lim - size : 0);
  }
  return room;
}

void ensure_room(const std::string& path, std::uintmax_t bytes, const std::string& what) {
  const std::uintmax_t room = room_to_write(path);
  if (room < bytes)
    throw IoError(path + ": not enough room for " + what + " (" + std::to_string(bytes / 1024) + " KiB needed, " + std::to_string(room / 1024) +
                  " KiB left: disk full or file-size limit); the file is complete up to its previous output");
}

}  // namespace granulate
