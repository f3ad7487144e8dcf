// pom_memory_owner: the node class MemoryOwner is in memory_owner_node.hpp; this is its process.
#include "memory_owner_node.hpp"

int main(int argc, char** argv) {
  return pom::node::run_node<pom::node::MemoryOwner>(
      argc, argv, "memory_owner",
      "The memory owner: applies memory updates from reid, relations and vlm_state, persists "
      "them in a SQLite file and publishes the memory on pom/object.");
}
