// pom_reid: the node class Reid is in reid_node.hpp; this is its process.
#include "reid_node.hpp"

int main(int argc, char** argv) {
  return pom::node::run_node<pom::node::Reid>(
      argc, argv, "reid", "Re-identification and the memory update of Algorithm 4.");
}
