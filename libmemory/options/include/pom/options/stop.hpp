#pragma once
// The stop flag every POM program loops on: SIGINT and SIGTERM (and SIGHUP when asked) set it;
// a program that has finished its job sets it itself.

namespace pom::options {

//! Installs the handlers (SIGINT, SIGTERM; SIGHUP too with `hangup`).
void install_stop_handlers(bool hangup = false);
bool stop_requested();
void request_stop();

}  // namespace pom::options
