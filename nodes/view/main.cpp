// pom_view: the node class View is in view_node.hpp; this is its process.
#include "view_node.hpp"

int main(int argc, char** argv) {
  return pom::node::run_node<pom::node::View>(
      argc, argv, "view",
      "Serves a live 3D view of the memory (boxes, relations, camera trajectory, keyframe, "
      "object list, time slider) to a browser on 127.0.0.1.");
}
