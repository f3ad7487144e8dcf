// pom_vlm_state: the node class VlmState is in vlm_state_node.hpp; this is its process.
#include "vlm_state_node.hpp"

int main(int argc, char** argv) {
  return pom::node::run_node<pom::node::VlmState>(
      argc, argv, "vlm_state",
      "Sets STATE (open, close, in hand, normal) from pom/narration with built-in verb rules.");
}
