#include "security.hpp"

#include <dds/dds.h>

#include <cstdlib>
#include <filesystem>

namespace pom::node {
namespace {

std::optional<SecurityFiles>& current() {
  static std::optional<SecurityFiles> files;
  return files;
}

std::string file_property(const std::string& path) {
  return "file:" + std::filesystem::absolute(path).string();
}

}  // namespace

std::string default_security_dir() {
  if (const char* d = std::getenv("POM_SECURITY_DIR"); d && *d) return d;
  if (const char* x = std::getenv("XDG_CONFIG_HOME"); x && *x)
    return (std::filesystem::path(x) / "pom" / "security").string();
  const char* home = std::getenv("HOME");
  return (std::filesystem::path(home && *home ? home : ".") / ".config" / "pom" / "security")
      .string();
}

SecurityFiles security_files(const std::string& dir, const std::string& identity) {
  namespace fs = std::filesystem;
  if (identity.empty() || identity.find('/') != std::string::npos || identity == "." ||
      identity == "..") {
    throw InputError("security identity '" + identity + "' is not a name");
  }
  const fs::path d(dir), id = d / identity;
  SecurityFiles f{dir,
                  identity,
                  (d / "ca.pem").string(),
                  (d / "governance.p7s").string(),
                  (id / "cert.pem").string(),
                  (id / "key.pem").string(),
                  (id / "permissions.p7s").string()};
  for (const std::string* p :
       {&f.ca, &f.governance, &f.certificate, &f.private_key, &f.permissions}) {
    std::error_code ec;
    if (!fs::is_regular_file(*p, ec)) {
      throw InputError("DDS Security is on but " + *p + " is missing (identity '" + identity +
                       "'): make the graph's certificates with `pom_make_certs " + dir +
                       "` (launch_scripts/make_certs.sh), or run with --security off");
    }
  }
  return f;
}

void set_process_security(std::optional<SecurityFiles> files) { current() = std::move(files); }

const std::optional<SecurityFiles>& process_security() { return current(); }

void add_security_properties(dds_qos* qos, const SecurityFiles& f) {
  // The plug-ins are Cyclone's own (libdds_security_auth, _ac, _crypto), named as Cyclone's
  // built-in defaults name them (its dlopen finds them in its own library folder); with QoS
  // properties all three must be named.
  dds_qset_prop(qos, "dds.sec.auth.library.path", "dds_security_auth");
  dds_qset_prop(qos, "dds.sec.auth.library.init", "init_authentication");
  dds_qset_prop(qos, "dds.sec.auth.library.finalize", "finalize_authentication");
  dds_qset_prop(qos, "dds.sec.access.library.path", "dds_security_ac");
  dds_qset_prop(qos, "dds.sec.access.library.init", "init_access_control");
  dds_qset_prop(qos, "dds.sec.access.library.finalize", "finalize_access_control");
  dds_qset_prop(qos, "dds.sec.crypto.library.path", "dds_security_crypto");
  dds_qset_prop(qos, "dds.sec.crypto.library.init", "init_crypto");
  dds_qset_prop(qos, "dds.sec.crypto.library.finalize", "finalize_crypto");
  dds_qset_prop(qos, "dds.sec.auth.identity_ca", file_property(f.ca).c_str());
  dds_qset_prop(qos, "dds.sec.auth.identity_certificate", file_property(f.certificate).c_str());
  dds_qset_prop(qos, "dds.sec.auth.private_key", file_property(f.private_key).c_str());
  dds_qset_prop(qos, "dds.sec.access.permissions_ca", file_property(f.ca).c_str());
  dds_qset_prop(qos, "dds.sec.access.governance", file_property(f.governance).c_str());
  dds_qset_prop(qos, "dds.sec.access.permissions", file_property(f.permissions).c_str());
}

}  // namespace pom::node
