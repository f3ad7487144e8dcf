#pragma once
// A map that keeps the newest `capacity` keys, in the order they were first added: the refused
// update ids a Memory remembers, the recent acks a memory owner can repeat.

#include <cstddef>
#include <deque>
#include <unordered_map>
#include <utility>

namespace pom {

template <class K, class V>
class BoundedMap {
 public:
  explicit BoundedMap(std::size_t capacity) : capacity_(capacity) {}

  //! Adds `key` -> `value` unless `key` is held already (then nothing changes); the oldest key
  //! goes when the map is over its capacity. Returns whether it was added.
  bool add(const K& key, V value) {
    if (!by_key_.emplace(key, std::move(value)).second) return false;
    order_.push_back(key);
    if (order_.size() > capacity_) {
      by_key_.erase(order_.front());
      order_.pop_front();
    }
    return true;
  }
  //! The value of `key`, or nullptr.
  const V* find(const K& key) const {
    const auto it = by_key_.find(key);
    return it == by_key_.end() ? nullptr : &it->second;
  }
  //! f(key, value) for every entry, oldest first.
  template <class F>
  void for_each(F&& f) const {
    for (const K& k : order_) f(k, by_key_.at(k));
  }
  void clear() {
    by_key_.clear();
    order_.clear();
  }
  std::size_t size() const { return order_.size(); }

 private:
  std::size_t capacity_;
  std::unordered_map<K, V> by_key_;
  std::deque<K> order_;  //!< oldest first
};

}  // namespace pom
