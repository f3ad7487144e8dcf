#include "claim.hpp"

#include <cstdio>
#include <ctime>

namespace pom::node {

bool precedes(const ClaimInfo& a, const ClaimInfo& b) {
  if (a.serving() != b.serving()) return a.serving();
  if (a.start_ns != b.start_ns) return a.start_ns < b.start_ns;
  return a.token < b.token;
}

std::string describe(const ClaimInfo& c) {
  const std::time_t secs = std::time_t(c.start_ns / 1000000000);
  std::tm tm{};
  localtime_r(&secs, &tm);
  char when[32];
  std::strftime(when, sizeof when, "%Y-%m-%d %H:%M:%S", &tm);
  char token[17];
  std::snprintf(token, sizeof token, "%016llx", static_cast<unsigned long long>(c.token));
  return "pid " + std::to_string(c.pid) + " on host " + c.host + ", " + c.resource + " (token " +
         token + ", " + (c.serving() ? "serving" : "claiming") + " since " + when + ")";
}

void ClaimRoster::announce(const ClaimInfo& c) {
  gone_.erase(c.token);
  alive_[c.token] = c;
  elect();
}

void ClaimRoster::gone(std::uint64_t token) {
  if (alive_.erase(token)) gone_.insert(token);
  elect();
}

void ClaimRoster::elect() {
  const ClaimInfo* best = nullptr;
  for (const auto& [token, c] : alive_) {
    if (c.serving() && (!best || precedes(c, *best))) best = &c;
  }
  // Nobody serves: the last one followed stays followed (its last samples still count).
  if (!best) return;
  if (!followed_ || followed_->token != best->token) ++generation_;
  followed_ = *best;
}

const ClaimInfo* ClaimRoster::followed() const { return followed_ ? &*followed_ : nullptr; }

Verdict ClaimRoster::verdict(std::uint64_t token) const {
  if (followed_ && followed_->token == token) return Verdict::kAccept;
  if (gone_.count(token)) return Verdict::kDrop;
  return Verdict::kHold;
}

std::optional<ClaimInfo> ClaimRoster::rival_of(const ClaimInfo& self) const {
  std::optional<ClaimInfo> rival;
  for (const auto& [token, c] : alive_) {
    if (token == self.token || !precedes(c, self)) continue;
    if (!rival || precedes(c, *rival)) rival = c;
  }
  return rival;
}

}  // namespace pom::node
