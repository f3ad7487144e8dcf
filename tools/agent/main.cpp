// pom_agent: answers a question about the memory with an LLM and the tool server (Appendix F).
//   pom_agent ask "QUESTION" [--tools URL] [--token-env VAR] [--config FILE] [--json]
//             [--max-iterations N]

#include <iostream>

#include "agent_cli.hpp"

int main(int argc, char** argv) {
  pom::agent::AgentOptions options;
  if (const auto code = pom::agent::parse_agent_options(argc, argv, options)) return *code;
  return pom::agent::run_agent(options, std::cout, std::cerr);
}
