#pragma once
// Output folders: created on demand, an earlier run never silently replaced, and never truncated in place.
#include <cstdint>
#include <string>
#include <vector>

namespace granulate {

/// Makes `dir` ready for a new run that writes `run_files` (names inside dir). Throws IoError when dir
/// cannot be created or is not a writable folder; throws InputError when dir already holds one of
/// run_files and `overwrite` is false. With `overwrite`, the earlier files are unlinked (removed, not
/// truncated) before the run creates new ones, so a program still reading an old file keeps its data.
void prepare_output_dir(const std::string& dir, const std::vector<std::string>& run_files, bool overwrite);

/// Bytes that can still be appended to the file at `path`: the free space of its file system, and the
/// process's file-size limit (RLIMIT_FSIZE) less the file's size, whichever is smaller.
std::uintmax_t room_to_write(const std::string& path);

/// Throws IoError when fewer than `bytes` can be appended to `path` (a full disk caught before a write:
/// HDF5 cannot always keep a file readable when a write fails half-way, so the writers check first).
void ensure_room(const std::string& path, std::uintmax_t bytes, const std::string& what);

}  // namespace granulate
