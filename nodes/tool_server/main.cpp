// pom_tool_server: the node class ToolServer is in tool_server_node.hpp; this is its process.
#include "tool_server_node.hpp"

int main(int argc, char** argv) {
  return pom::node::run_node<pom::node::ToolServer>(
      argc, argv, "tool_server",
      "Serves the perception tools (query_db, retrieval, temporal/spatial localisation, VQA, "
      "listings, action preconditions) over HTTP/JSON and pom/tool_request.");
}
