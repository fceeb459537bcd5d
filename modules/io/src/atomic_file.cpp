#include "atomic_file.h"

#include <pss/common/exceptions.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace pss {
namespace io {
namespace detail {
namespace {

namespace fs = std::filesystem;

// umask without changing it (umask(2) can only be read by setting it, which races other threads).
mode_t currentUmask() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("Umask:", 0) == 0) return static_cast<mode_t>(std::strtol(line.c_str() + 6, nullptr, 8));
  return 022;
}

bool syncPath(const std::string& path, int flags) {
  const int fd = ::open(path.c_str(), flags);
  if (fd < 0) return false;
  const bool ok = ::fsync(fd) == 0;
  ::close(fd);
  return ok;
}

}  // namespace

std::string quoted(const std::string& path) { return "'" + path + "'"; }

void writeAtomically(const std::string& fn, const std::string& path,
                     const std::function<std::string(const std::string& tmp)>& write) {
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw IOError(fn + ": cannot write " + quoted(path) + ": the directory " + quoted(dir.string()) + " does not exist");
  if (fs::is_directory(target, ec)) throw IOError(fn + ": cannot write " + quoted(path) + ": it is a directory");

  // Keep the mode of a file being replaced; a new one gets 0666 minus the umask.
  mode_t mode = 0666 & ~currentUmask();
  struct stat old_stat;
  if (::stat(path.c_str(), &old_stat) == 0) mode = old_stat.st_mode & 07777;

  std::string tmp = (dir / ("." + target.filename().string() + ".tmp.XXXXXX")).string();
  const int fd = ::mkstemp(&tmp[0]);
  if (fd < 0) throw IOError(fn + ": cannot create a temporary file in " + quoted(dir.string()) + ": " + std::strerror(errno));
  ::fchmod(fd, mode);
  ::close(fd);

  const auto fail = [&](const std::string& why) {
    std::remove(tmp.c_str());
    return IOError(fn + ": cannot write " + quoted(path) + ": " + why);
  };
  std::string why;
  try {
    why = write(tmp);
  } catch (const std::exception& e) {
    throw fail(e.what());
  }
  if (!why.empty()) throw fail(why);
  if (!syncPath(tmp, O_RDONLY)) throw fail(std::string("fsync failed: ") + std::strerror(errno));
  if (std::rename(tmp.c_str(), path.c_str()) != 0) throw fail(std::string("rename failed: ") + std::strerror(errno));
  syncPath(dir.string(), O_RDONLY | O_DIRECTORY);  // make the rename itself durable; best effort
}

}  // namespace detail
}  // namespace io
}  // namespace pss
