#pragma once
// Command line of pom_sim, parsed apart from main() so the tests can check its errors.

#include <string>
#include <vector>

#include "pom/sim/simulator.hpp"

namespace pom::sim {

struct SimCli {
  SimOptions options;
  std::string out;
  bool help = false;
  bool list = false;
  bool quiet = false;
  std::string error;  //!< non-empty: a usage error (pom_sim exits with 2)
};

//! Parses the arguments after the program name. Prints nothing: a refused command line is
//! described by `error` (naming the flag), --help sets `help` (sim_usage() is the text).
SimCli parse_sim_cli(const std::vector<std::string>& args);
//! The --help text: the flags and the scenarios.
std::string sim_usage();

}  // namespace pom::sim
