// pom_monitor: the node class Monitor is in monitor_node.hpp; this is its process.
#include "monitor_node.hpp"

int main(int argc, char** argv) {
  return pom::node::run_node<pom::node::Monitor>(argc, argv, "monitor",
                                                 "Prints the Health heartbeat of every node.");
}
