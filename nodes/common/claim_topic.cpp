#include "claim_topic.hpp"

#include <unistd.h>

#include <random>
#include <thread>

#include "convert.hpp"
#include "node.hpp"
#include "topic_registry.hpp"

namespace pom::node {
namespace {

ClaimInfo from_msg(const pom_msgs_Claim& m) {
  ClaimInfo c;
  c.token = m.token;
  c.state = m.state == pom_msgs_CLAIM_SERVING ? ClaimState::kServing : ClaimState::kClaiming;
  c.resource = str(m.resource);
  c.host = str(m.host);
  c.pid = m.pid;
  c.start_ns = m.start_ns;
  return c;
}

std::string hostname() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "?";
  return buf;
}

}  // namespace

std::uint64_t random_token() {
  std::random_device rd;
  std::uint64_t t = 0;
  while (t == 0) t = (std::uint64_t(rd()) << 32) ^ rd() ^ (std::uint64_t(getpid()) << 16);
  return t;
}

ClaimWatcher::ClaimWatcher(const Participant& p, const char* topic)
    : topic_(make_topic(p, topic)), reader_(p, topic_) {}

bool ClaimWatcher::poll() {
  bool changed = false;
  reader_.take_alive(
      [&](const pom_msgs_Claim& m, const dds_sample_info_t&) {
        roster_.announce(from_msg(m));
        changed = true;
      },
      [&](const pom_msgs_Claim& m, const dds_sample_info_t&) {
        roster_.gone(m.token);
        changed = true;
      });
  return changed;
}

Claimant::Claimant(const Participant& p, const char* topic, std::string what, std::string resource)
    : watcher_(p, topic),
      writer_(p, watcher_.topic()),
      what_(std::move(what)),
      domain_(int(p.domain())) {
  self_.token = random_token();
  self_.state = ClaimState::kClaiming;
  self_.resource = std::move(resource);
  self_.host = hostname();
  self_.pid = int(getpid());
  self_.start_ns = now_ns();
  write();
  announced_ = std::chrono::steady_clock::now();
}

Claimant::~Claimant() {
  try {
    Msg<pom_msgs_Claim> key(&pom_msgs_Claim_desc);
    key->token = self_.token;
    key->resource = dup("");
    key->host = dup("");
    writer_.dispose(*key);
  } catch (const std::exception&) {
    // The lease expires instead.
  }
}

void Claimant::write() {
  Msg<pom_msgs_Claim> m(&pom_msgs_Claim_desc);
  m->token = self_.token;
  m->state = self_.serving() ? pom_msgs_CLAIM_SERVING : pom_msgs_CLAIM_CLAIMING;
  m->resource = dup(self_.resource);
  m->host = dup(self_.host);
  m->pid = self_.pid;
  m->start_ns = self_.start_ns;
  writer_.write(*m);
}

void Claimant::refuse_if_preceded() {
  watcher_.poll();
  if (const std::optional<ClaimInfo> rival = watcher_.roster().rival_of(self_)) {
    throw ClaimRefused("another " + what_ + " holds domain " + std::to_string(domain_) + ": " +
                       describe(*rival) + "; this " + what_ + " (pid " + std::to_string(self_.pid) +
                       ", " + self_.resource + ") gives way");
  }
}

void Claimant::settle(std::chrono::milliseconds window) {
  const auto end = announced_ + window;
  while (!stop_requested()) {
    refuse_if_preceded();
    if (std::chrono::steady_clock::now() >= end) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

void Claimant::serve() {
  refuse_if_preceded();
  self_.state = ClaimState::kServing;
  write();
}

void Claimant::check() { refuse_if_preceded(); }

}  // namespace pom::node
