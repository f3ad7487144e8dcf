// pom_lifting: the node class Lifting is in lifting_node.hpp; this is its process.
#include "lifting_node.hpp"

int main(int argc, char** argv) {
  return pom::node::run_node<pom::node::Lifting>(
      argc, argv, "lifting", "Lifts detections to world boxes and features (Appendix B).");
}
