#include "pom/memory/store_lock.hpp"

#include <errno.h>  // program_invocation_short_name (glibc)
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <string>
#include <system_error>

#include "pom/memory/errors.hpp"

namespace pom {
namespace {

// Who holds the lock, from what the holder wrote into the file ("1234 pom_memory_owner").
std::string holder_of(int fd) {
  char buf[256];
  const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  if (n <= 0) return "another process (it has not written its pid yet)";
  buf[n] = '\0';
  char* end = nullptr;
  const long pid = std::strtol(buf, &end, 10);
  if (end == buf || pid <= 0)
    return "another process (lock file content '" + std::string(buf) + "')";
  std::string program = end;
  program.erase(0, program.find_first_not_of(' '));
  program.erase(program.find_last_not_of(" \n") + 1);
  std::string who = "pid " + std::to_string(pid);
  if (!program.empty()) who += " (" + program + ")";
  if (pid == ::getpid()) who += ", this process";
  return who;
}

}  // namespace

std::string StoreLock::lock_path(const std::string& db_path) {
  std::error_code ec;
  const std::filesystem::path real = std::filesystem::weakly_canonical(db_path, ec);
  return (ec ? db_path : real.string()) + ".lock";
}

StoreLock::StoreLock(const std::string& db_path) : path_(lock_path(db_path)) {
  // The last holder removes the file when it lets go, so the file this process opened may be
  // gone (or replaced by a newer one) by the time it has the lock: it then holds a lock nobody
  // else looks at, and tries again on the file that is there now.
  constexpr int kAttempts = 100;
  for (int attempt = 0; attempt < kAttempts && fd_ < 0; ++attempt) {
    const int fd = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
      throw StoreError(db_path + ": cannot create the lock file " + path_ + ": " +
                       std::strerror(errno));
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      const std::string who = holder_of(fd);
      ::close(fd);
      if (err == EWOULDBLOCK) {
        throw StoreError(db_path + " is held by " + who + ": one writer per database (lock file " +
                         path_ + "); stop that process first, or read the store read-only");
      }
      throw StoreError(db_path + ": cannot lock " + path_ + ": " + std::strerror(err));
    }
    struct stat held {};
    struct stat now {};
    if (::fstat(fd, &held) == 0 && ::stat(path_.c_str(), &now) == 0 && held.st_dev == now.st_dev &&
        held.st_ino == now.st_ino) {
      fd_ = fd;
    } else {
      ::close(fd);
    }
  }
  if (fd_ < 0) throw StoreError(db_path + ": the lock file " + path_ + " keeps being replaced");
  const std::string me =
      std::to_string(::getpid()) + " " + std::string(program_invocation_short_name) + "\n";
  if (::ftruncate(fd_, 0) != 0 ||
      ::pwrite(fd_, me.data(), me.size(), 0) != static_cast<ssize_t>(me.size())) {
    const std::string msg = std::strerror(errno);
    ::unlink(path_.c_str());
    ::close(fd_);
    throw StoreError(db_path + ": cannot write the lock file " + path_ + ": " + msg);
  }
}

StoreLock::~StoreLock() {
  // Removed while still held: a process that opened it meanwhile finds it gone and tries again.
  ::unlink(path_.c_str());
  ::close(fd_);
}

}  // namespace pom
