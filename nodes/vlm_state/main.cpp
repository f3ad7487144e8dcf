// pom_vlm_state: the node class VlmState is in vlm_state_node.hpp; this is its process.
#include "vlm_state_node.hpp"

int main(int argc, char** argv) {
  return pom::node::run_node<pom::node::VlmState>(
      argc, argv, "vlm_state",
      "Decides the actions of pom/narration (Appendix D: objects, association, STATE) with "
      "built-in rules or an LLM / VLM, and sends STATE and the action buffer to the memory "
      "owner.");
}
