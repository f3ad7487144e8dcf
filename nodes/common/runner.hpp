#pragma once
// The node runner. A node is a class (as a ROS 2 component is) with its state in members:
//
//   class Detector : public Node {
//    public:
//     struct Options { ... };                                   // its own flags / YAML keys
//     static void declare(options::OptionSet& set, Options& o); // declares them
//     Detector(NodeContext& ctx, const Options& o);             // makes readers and writers
//     void spin_once() override;                                // one turn of the loop
//   };
//   int main(int argc, char** argv) { return run_node<Detector>(argc, argv, "detector", "..."); }
//
// run_node parses the common and the node's options (exit 2 naming a bad flag or key), points
// Cyclone at the DDS config, installs the SIGINT/SIGTERM stop, makes the participant, the
// health heartbeat and the waitset (NodeContext), builds the node and loops: wait for data on
// any reader made through the context (or the node's period), publish health once a second,
// spin_once(). An exception out of the constructor or spin_once() ends the node with exit 1
// after logging it ("fatal: ..."), or with exit 5 when another process holds the claim the node
// needs ("refused: ...", claim.hpp: a second memory owner on the domain).

#include <chrono>
#include <map>
#include <memory>
#include <string>

#include "claim_topic.hpp"
#include "dds.hpp"
#include "node.hpp"
#include "pom/options/option_set.hpp"
#include "topic_registry.hpp"

namespace pom::node {

//! What the runner owns for a node: participant, topics by registry name, health, waitset.
class NodeContext {
 public:
  explicit NodeContext(const NodeOptions& o);
  NodeContext(const NodeContext&) = delete;
  NodeContext& operator=(const NodeContext&) = delete;

  const NodeOptions& options() const { return options_; }
  const std::string& name() const { return options_.name; }
  bool realtime() const { return options_.realtime(); }
  const Participant& participant() const { return participant_; }
  Health& health() { return health_; }
  WaitSet& waitset() { return waitset_; }
  void log(const std::string& message) const { pom::node::log(options_.name, message); }

  //! The registry's topic `name`, made once, with the registry's QoS profile; in realtime mode
  //! a stream keeps only the newest samples (QosProfile::kLatest).
  const Topic& topic(const char* name);
  //! A reader of topic `name` whose data wakes the loop; throws DdsError when T is not the
  //! topic's type.
  template <typename T>
  Reader<T> reader(const char* name) {
    Reader<T> r(participant_, typed_topic<T>(name));
    waitset_.attach(r.get());
    return r;
  }
  template <typename T>
  Writer<T> writer(const char* name) {
    return Writer<T>(participant_, typed_topic<T>(name));
  }
  //! The claims on pom/owner, made on first use (their data wakes the loop): the owner that
  //! this node's readers of pom/object and pom/update_ack follow (claim.hpp).
  ClaimWatcher& owners();

 private:
  template <typename T>
  const Topic& typed_topic(const char* name) {
    const Topic& t = topic(name);
    if (t.descriptor() != descriptor_of<T>()) {
      throw DdsError(std::string("topic ") + name + " carries " + t.descriptor()->m_typename +
                     ", not " + descriptor_of<T>()->m_typename);
    }
    return t;
  }

  NodeOptions options_;
  Participant participant_;
  std::map<std::string, std::unique_ptr<Topic>> topics_;
  Health health_;
  WaitSet waitset_;
  std::unique_ptr<ClaimWatcher> owners_;
};

//! The base of every node.
class Node {
 public:
  virtual ~Node() = default;
  //! One turn of the loop, after the waitset woke (data) or period() passed.
  virtual void spin_once() = 0;
  //! How long the loop waits for data before calling spin_once() anyway.
  virtual std::chrono::milliseconds period() const { return std::chrono::milliseconds(200); }
  //! Called once after the loop ended on a stop request.
  virtual void on_stop() {}
};

namespace detail {
//! The loop: until a stop is requested, wait, tick the health, spin the node.
void spin(NodeContext& ctx, Node& node);
int fatal(const std::string& name, const std::exception& e);
//! Another process holds the claim this node needs (claim.hpp): logged, exit code 5.
int refused(const std::string& name, const ClaimRefused& e);
constexpr int kExitRefused = 5;
}  // namespace detail

//! Runs node class N as a process (see the header comment). Returns the exit code.
template <typename N>
int run_node(int argc, char** argv, const std::string& name, const std::string& description) {
  NodeOptions common;
  common.name = name;
  typename N::Options own;
  options::OptionSet set("pom_" + name, description);
  declare_common(set, common);
  N::declare(set, own);
  if (const auto code = set.parse(argc, argv)) return *code;
  use_dds_config(common);
  install_stop_handlers();
  try {
    use_security(common);
    NodeContext ctx(common);
    N node(ctx, own);
    detail::spin(ctx, node);
    node.on_stop();
  } catch (const ClaimRefused& e) {
    return detail::refused(name, e);
  } catch (const std::exception& e) {
    return detail::fatal(name, e);
  }
  return 0;
}

}  // namespace pom::node
