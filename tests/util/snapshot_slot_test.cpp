// SPDX-License-Identifier: MIT
#include <memory>
#include <utility>

#include <catch2/catch.hpp>

#include <rtmba/util/snapshot_slot.hpp>

using rtmba::SnapshotSlot;

TEST_CASE("SnapshotSlot: store publishes a new snapshot and counts only real changes", "[util]") {
  SnapshotSlot<int> slot;
  CHECK(slot.load() == nullptr);
  CHECK(slot.changes() == 0);
  auto one = std::make_shared<const int>(1);
  CHECK(slot.store(one));
  CHECK(slot.load() == one);
  CHECK(slot.changes() == 1);
  CHECK_FALSE(slot.store(one));  // the same pointer again is no change
  CHECK(slot.changes() == 1);
  auto two = std::make_shared<const int>(2);
  CHECK(slot.store(two));
  const auto [now, changes] = slot.load_with_changes();
  CHECK(*now == 2);
  CHECK(changes == 2);
}

TEST_CASE("SnapshotSlot: the replaced snapshot is released, readers keep theirs", "[util]") {
  auto first = std::make_shared<const int>(1);
  std::weak_ptr<const int> watch = first;
  SnapshotSlot<int> slot(std::move(first));
  std::shared_ptr<const int> reader = slot.load();
  slot.store(std::make_shared<const int>(2));
  CHECK(*reader == 1);  // a reader's snapshot stays valid and unchanged
  CHECK_FALSE(watch.expired());
  reader.reset();
  CHECK(watch.expired());  // no copy of the old snapshot is left behind
}

TEST_CASE("SnapshotSlot: copies share the snapshot and change count, then diverge", "[util]") {
  SnapshotSlot<int> a(std::make_shared<const int>(7));
  a.store(std::make_shared<const int>(8));
  SnapshotSlot<int> b(a);
  CHECK(b.load() == a.load());
  CHECK(b.changes() == 1);  // the constructor's snapshot is no change, the store is
  b.store(std::make_shared<const int>(9));
  CHECK(*a.load() == 8);
  CHECK(*b.load() == 9);
  SnapshotSlot<int> c;
  c = b;
  CHECK(*c.load() == 9);
  CHECK(c.changes() == 2);
  SnapshotSlot<int> d(std::move(c));
  CHECK(*d.load() == 9);
  SnapshotSlot<int> e;
  e = std::move(d);
  CHECK(*e.load() == 9);
  CHECK(e.changes() == 2);
}
