#include "granulate/errors.hpp"

#include <H5Cpp.h>

#include <filesystem>
#include <new>

#include "granulate/config.hpp"
#include "granulate/log.hpp"

namespace granulate {

std::string clip(const std::string& value, std::size_t max) {
  if (value.size() <= max) return value;
  return value.substr(0, max) + "... (" + std::to_string(value.size()) + " characters)";
}

int report_exception(const std::string& context) {
  Log& log = Log::get();
  const std::string pre = context.empty() ? "" : context + ": ";
  try {
    throw;
  } catch (const cfg::ConfigError& e) {
    log.error(e.what());
    return exit_code::kInput;
  } catch (const InputError& e) {
    log.error(pre + e.what());
    return exit_code::kInput;
  } catch (const IoError& e) {
    log.error(e.what());
    return exit_code::kIo;
  } catch (const std::filesystem::filesystem_error& e) {
    log.error(std::string("file system: ") + e.what());
    return exit_code::kIo;
  } catch (const H5::Exception& e) {
    log.error("HDF5: " + e.getFuncName() + ": " + e.getDetailMsg() + " (disk full, or the file held by another program?)");
    return exit_code::kIo;
  } catch (const std::bad_alloc&) {
    log.error(pre + "out of memory");
    return exit_code::kInternal;
  } catch (const std::exception& e) {
    log.error(pre + "internal error: " + e.what());
    return exit_code::kInternal;
  } catch (...) {
    log.error(pre + "internal error (unknown exception)");
    return exit_code::kInternal;
  }
}

}  // namespace granulate
