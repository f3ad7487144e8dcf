// Claims of a domain (nodes/common/claim.hpp): which claim precedes which, whom a reader
// follows, what it does with samples of an owner it does not follow, and when a claimant must
// give way. Plain logic, no DDS.
#include "claim.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace pom::node {
namespace {

ClaimInfo claim(std::uint64_t token, ClaimState state, std::int64_t start_ns) {
  ClaimInfo c;
  c.token = token;
  c.state = state;
  c.start_ns = start_ns;
  c.resource = "/data/" + std::to_string(token) + ".db";
  c.host = "robot1";
  c.pid = int(1000 + token);
  return c;
}

constexpr auto kClaiming = ClaimState::kClaiming;
constexpr auto kServing = ClaimState::kServing;

TEST(Claim, ServingPrecedesClaimingThenTheEarlierStartThenTheSmallerToken) {
  // An owner already serving is never displaced by a newcomer, even one whose clock is behind.
  EXPECT_TRUE(precedes(claim(9, kServing, 500), claim(1, kClaiming, 100)));
  EXPECT_FALSE(precedes(claim(1, kClaiming, 100), claim(9, kServing, 500)));
  // Two of the same state: the earlier start.
  EXPECT_TRUE(precedes(claim(9, kClaiming, 100), claim(1, kClaiming, 101)));
  EXPECT_TRUE(precedes(claim(9, kServing, 100), claim(1, kServing, 101)));
  // The same instant: the smaller token, the same way on every process.
  EXPECT_TRUE(precedes(claim(3, kClaiming, 100), claim(7, kClaiming, 100)));
  EXPECT_FALSE(precedes(claim(7, kClaiming, 100), claim(3, kClaiming, 100)));
  EXPECT_FALSE(precedes(claim(3, kClaiming, 100), claim(3, kClaiming, 100)));
}

TEST(Claim, DescribeNamesPidHostResourceAndState) {
  const std::string d = describe(claim(0x2a, kServing, 1'700'000'000'000'000'000));
  EXPECT_NE(d.find("pid 1042"), std::string::npos) << d;
  EXPECT_NE(d.find("host robot1"), std::string::npos) << d;
  EXPECT_NE(d.find("/data/42.db"), std::string::npos) << d;
  EXPECT_NE(d.find("token 000000000000002a"), std::string::npos) << d;
  EXPECT_NE(d.find("serving since 2023-11-1"), std::string::npos) << d;
}

TEST(ClaimRoster, TwoClaimantsOfTheSameInstantResolveToExactlyOne) {
  const ClaimInfo a = claim(5, kClaiming, 100), b = claim(8, kClaiming, 100);
  ClaimRoster seen_by_a, seen_by_b;  // each sees both, in another order
  seen_by_a.announce(a);
  seen_by_a.announce(b);
  seen_by_b.announce(b);
  seen_by_b.announce(a);
  EXPECT_FALSE(seen_by_a.rival_of(a).has_value());  // a goes on
  ASSERT_TRUE(seen_by_b.rival_of(b).has_value());   // b gives way, naming a
  EXPECT_EQ(seen_by_b.rival_of(b)->token, 5u);
  // Nobody serves yet: nobody is followed.
  EXPECT_EQ(seen_by_a.followed(), nullptr);
}

TEST(ClaimRoster, ASecondOwnerFindsTheServingOneAndTheServingOneIgnoresItsClaim) {
  ClaimRoster r;
  const ClaimInfo first = claim(9, kServing, 500), second = claim(1, kClaiming, 100);
  r.announce(first);
  r.announce(second);
  ASSERT_TRUE(r.rival_of(second).has_value());
  EXPECT_EQ(r.rival_of(second)->token, 9u);
  EXPECT_FALSE(r.rival_of(first).has_value());
  ASSERT_NE(r.followed(), nullptr);
  EXPECT_EQ(r.followed()->token, 9u);
}

TEST(ClaimRoster, TwoServingOwnersThatMissedEachOtherTheLaterGivesWay) {
  ClaimRoster r;
  const ClaimInfo early = claim(20, kServing, 100), late = claim(10, kServing, 200);
  r.announce(late);
  ASSERT_EQ(r.followed()->token, 10u);
  r.announce(early);
  EXPECT_EQ(r.followed()->token, 20u);
  ASSERT_TRUE(r.rival_of(late).has_value());
  EXPECT_FALSE(r.rival_of(early).has_value());
}

TEST(ClaimRoster, SamplesOfTheFollowedOwnerAreTakenOthersHeldOrDropped) {
  ClaimRoster r;
  EXPECT_EQ(r.verdict(7), Verdict::kHold);  // not announced yet
  r.announce(claim(7, kServing, 100));
  EXPECT_EQ(r.verdict(7), Verdict::kAccept);
  r.announce(claim(8, kClaiming, 200));
  EXPECT_EQ(r.verdict(8), Verdict::kHold);  // may serve once 7 is gone
  r.gone(8);
  EXPECT_EQ(r.verdict(8), Verdict::kDrop);  // went away without leading
  EXPECT_EQ(r.verdict(99), Verdict::kHold);
}

TEST(ClaimRoster, AGoneOwnerStaysFollowedUntilAnotherServes) {
  ClaimRoster r;
  r.announce(claim(7, kServing, 100));
  const std::uint64_t g = r.generation();
  r.gone(7);
  // Its last samples (written before it went) are still taken.
  ASSERT_NE(r.followed(), nullptr);
  EXPECT_EQ(r.verdict(7), Verdict::kAccept);
  // A restarted owner serves: followed from now on; the old one's late samples are dropped.
  r.announce(claim(11, kServing, 900));
  EXPECT_EQ(r.followed()->token, 11u);
  EXPECT_EQ(r.verdict(11), Verdict::kAccept);
  EXPECT_EQ(r.verdict(7), Verdict::kDrop);
  EXPECT_EQ(r.generation(), g + 1);
}

TEST(ClaimRoster, ARestartedOwnerIsHeldWhileTheKilledOneHasNotExpired) {
  ClaimRoster r;
  r.announce(claim(7, kServing, 100));   // killed -9: its claim lives until its lease expires
  r.announce(claim(11, kServing, 900));  // the restarted owner
  EXPECT_EQ(r.followed()->token, 7u);
  EXPECT_EQ(r.verdict(11), Verdict::kHold);
  r.gone(7);
  EXPECT_EQ(r.followed()->token, 11u);
  EXPECT_EQ(r.verdict(11), Verdict::kAccept);
}

using Held = HeldSamples<int>;
using Clock = Held::Clock;

TEST(HeldSamples, ReleasesInArrivalOrderOnceTheOwnerIsFollowed) {
  ClaimRoster r;
  Held h;
  std::vector<int> got;
  const auto push = [&](int v) { got.push_back(v); };
  const auto t = Clock::now();
  h.offer(r, 11, 1, t, push);  // the restarted owner's republication, before its claim arrives
  h.offer(r, 11, 2, t, push);
  h.offer(r, 5, 50, t, push);  // a second owner's object
  EXPECT_TRUE(got.empty());
  EXPECT_EQ(h.held(), 3u);
  r.announce(claim(11, kServing, 900));
  h.release(r, t, push);
  EXPECT_EQ(got, (std::vector<int>{1, 2}));
  h.offer(r, 11, 3, t, push);
  EXPECT_EQ(got, (std::vector<int>{1, 2, 3}));
  // The second owner gives way: its samples are thrown away, never applied.
  r.announce(claim(5, kClaiming, 950));
  r.gone(5);
  h.release(r, t, push);
  EXPECT_EQ(h.held(), 0u);
  EXPECT_EQ(h.discarded(), 1u);
  h.offer(r, 5, 51, t, push);
  EXPECT_EQ(got, (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(h.discarded(), 2u);
}

TEST(HeldSamples, AnOwnerThatNeverAnnouncesIsForgottenAfterMaxAgeAndTheLimitHolds) {
  ClaimRoster r;
  Held h(3, std::chrono::seconds(15));
  int delivered = 0;
  const auto count = [&](int) { ++delivered; };
  const auto t = Clock::now();
  for (int i = 0; i < 5; ++i) h.offer(r, 0, i, t, count);  // e.g. a replayed pom/object
  EXPECT_EQ(h.held(), 3u);
  EXPECT_EQ(h.discarded(), 2u);
  h.release(r, t + std::chrono::seconds(14), count);
  EXPECT_EQ(h.held(), 3u);
  h.release(r, t + std::chrono::seconds(16), count);
  EXPECT_EQ(h.held(), 0u);
  EXPECT_EQ(h.discarded(), 5u);
  EXPECT_EQ(delivered, 0);
}

}  // namespace
}  // namespace pom::node
