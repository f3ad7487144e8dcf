#pragma once
// DDS Security for the node graph (docs/security.md): every participant of a process
// authenticates with one identity (a certificate of the graph's CA) and may publish only the
// topics its signed permissions grant. The files are made by pom_make_certs
// (launch_scripts/make_certs.sh):
//   <dir>/ca.pem, <dir>/governance.p7s, <dir>/<identity>/{cert.pem,key.pem,permissions.p7s}
// Security is set per process (like CYCLONEDDS_URI): use_security() before the first
// Participant; every Participant made afterwards carries the identity's QoS properties.

#include <optional>
#include <string>

#include "pom/memory/errors.hpp"

struct dds_qos;

namespace pom::node {

//! The files of one identity, checked to exist.
struct SecurityFiles {
  std::string dir;       //!< the folder pom_make_certs wrote
  std::string identity;  //!< e.g. "reid": the subfolder, and the certificate's CN
  std::string ca;        //!< identity CA and permissions CA (one CA signs everything)
  std::string governance;
  std::string certificate, private_key, permissions;
};

//! The folder of the graph's certificates when none is given: $POM_SECURITY_DIR, else
//! $XDG_CONFIG_HOME/pom/security, else $HOME/.config/pom/security.
std::string default_security_dir();

//! The files of `identity` in `dir`; throws InputError naming the first missing file and the
//! command that makes it.
SecurityFiles security_files(const std::string& dir, const std::string& identity);

//! Every participant this process makes from now on uses `files` (nullopt: plain DDS).
void set_process_security(std::optional<SecurityFiles> files);
//! What set_process_security last set.
const std::optional<SecurityFiles>& process_security();

//! Adds the DDS Security properties of `files` to participant QoS `qos`.
void add_security_properties(dds_qos* qos, const SecurityFiles& files);

}  // namespace pom::node
