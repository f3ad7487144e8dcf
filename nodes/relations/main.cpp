// pom_relations: the node class Relations is in relations_node.hpp; this is its process.
#include "relations_node.hpp"

int main(int argc, char** argv) {
  return pom::node::run_node<pom::node::Relations>(
      argc, argv, "relations", "Relation update (on, uphold, in, contain) after each reid update.");
}
