#include "pacing.hpp"

#include <algorithm>
#include <filesystem>
#include <thread>

#include "node.hpp"
#include "topic_registry.hpp"

namespace pom::node {

std::unique_ptr<Claimant> claim_source(const Participant& p, const std::string& resource) {
  return std::make_unique<Claimant>(p, topics::kSource, "replay",
                                    std::filesystem::absolute(resource).string());
}

PaceAcks::PaceAcks(const Participant& p, Role role)
    : owners_(p, topics::kOwner),
      topic_(make_topic(p, topics::kUpdateAck)),
      acks_(Reader<pom_msgs_UpdateAck>(p, topic_), owners_),
      role_(role) {}

bool PaceAcks::owner_serving() {
  owners_.poll();
  dds_subscription_matched_status_t st{};
  dds_get_subscription_matched_status(acks_.reader(), &st);
  return owners_.roster().followed() != nullptr && st.current_count > 0;
}

void PaceAcks::wait_for_owner(std::chrono::duration<double> timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (!stop_requested() && !owner_serving() && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (!owner_serving()) log("replay", "no memory owner serves the domain yet; going on");
}

void PaceAcks::take(const std::function<void(const Ack&)>& on_ack) {
  acks_.take([&](const Ack& a) {
    if (a.role != role_) return;
    if (a.rejected()) {
      ++rejected_;
      log("replay", "frame " + std::to_string(a.frame_id) + " (stamp " + std::to_string(a.stamp) +
                        ") " + to_string(a.status) + " by " + std::string(pom::to_string(a.role)) +
                        ": " + a.reason);
    }
    on_ack(a);
  });
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(p * double(v.size())))];
}

}  // namespace pom::node
