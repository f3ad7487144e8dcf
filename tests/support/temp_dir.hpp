#pragma once
// A temporary folder for a test: fresh (emptied if it existed), unique per test program, tag,
// process and instance, and removed with everything in it at the end (never throwing).

#include <errno.h>  // program_invocation_short_name (glibc)
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <string>
#include <system_error>

namespace pom::test {

class TempDir {
 public:
  std::filesystem::path path;

  //! $TMPDIR/pom_<program>_<tag>_<pid>_<n>, created empty.
  explicit TempDir(const std::string& tag) : path(unique_path(tag)) {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  //! The path of `name` in the folder, as a string.
  std::string operator/(const std::string& name) const { return (path / name).string(); }
  std::string str() const { return path.string(); }

 private:
  static std::filesystem::path unique_path(const std::string& tag) {
    static std::atomic<int> count{0};
    return std::filesystem::temp_directory_path() /
           ("pom_" + std::string(program_invocation_short_name) + "_" + tag + "_" +
            std::to_string(::getpid()) + "_" + std::to_string(count++));
  }
};

}  // namespace pom::test
