#include "pom/options/install_paths.hpp"

#include <cstdlib>
#include <filesystem>

namespace pom::options {

namespace fs = std::filesystem;

std::string executable_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::current_path().string() : exe.parent_path().string();
}

std::string data_dir() {
  if (const char* d = std::getenv("POM_DATA_DIR"); d && *d) return d;
  return (fs::path(executable_dir()) / ".." / "share" / "pom").lexically_normal().string();
}

std::string config_path(const std::string& name) {
  return (fs::path(data_dir()) / "config" / name).string();
}

}  // namespace pom::options
