#include "runner.hpp"

namespace pom::node {

NodeContext::NodeContext(const NodeOptions& o)
    : options_(o),
      participant_(o.domain),
      health_(participant_, topic(topics::kHealth), o.name),
      waitset_(participant_) {}

const Topic& NodeContext::topic(const char* name) {
  auto it = topics_.find(name);
  if (it == topics_.end()) {
    it = topics_
             .emplace(name,
                      std::make_unique<Topic>(make_topic(participant_, name, options_.realtime())))
             .first;
  }
  return *it->second;
}

ClaimWatcher& NodeContext::owners() {
  if (!owners_) {
    owners_ = std::make_unique<ClaimWatcher>(participant_, topics::kOwner);
    waitset_.attach(owners_->reader());
  }
  return *owners_;
}

namespace detail {

void spin(NodeContext& ctx, Node& node) {
  while (!stop_requested()) {
    ctx.waitset().wait(node.period());
    ctx.health().tick();
    node.spin_once();
  }
}

int fatal(const std::string& name, const std::exception& e) {
  log(name, std::string("fatal: ") + e.what());
  return 1;
}

int refused(const std::string& name, const ClaimRefused& e) {
  log(name, std::string("refused: ") + e.what());
  return kExitRefused;
}

}  // namespace detail
}  // namespace pom::node
