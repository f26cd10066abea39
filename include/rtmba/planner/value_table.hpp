// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief ValueTable: the action values (and UCT visit counts) of every cell of a StateSpace,
/// behind per-state striped locks, shared by ValueIteration and UCT, with a wait-free policy read
/// (best_action(), select_action()).
///
/// Lock order: there is one kind of lock here, a stripe of `locks_`; a thread never holds two
/// stripes at once, and no stripe is held while calling out of this file (the callbacks of
/// `update()`/`inspect()` must not lock anything). best_action() and select_action() take no
/// lock at all: they read a per-cell atomic summary of the greedy actions that every update()
/// republishes before it releases its stripe.

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>

#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/striped_locks.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

namespace detail {

/// @brief A relaxed atomic counter or gauge that copies and moves by value (for statistics that
/// other threads read); moving is valid only while no other thread uses the source.
template <class T>
class RelaxedAtomic {
 public:
  RelaxedAtomic() = default;

  explicit RelaxedAtomic(T v) : v_(v) {}

  RelaxedAtomic(const RelaxedAtomic& o) noexcept : v_(o.load()) {}

  RelaxedAtomic& operator=(const RelaxedAtomic& o) noexcept {
    store(o.load());
    return *this;
  }

  ~RelaxedAtomic() = default;

  // No move members are declared, so a move is this copy.

  [[nodiscard]] T load() const noexcept { return v_.load(std::memory_order_relaxed); }

  void store(T v) noexcept { v_.store(v, std::memory_order_relaxed); }

  void add(T d) noexcept { v_.fetch_add(d, std::memory_order_relaxed); }

 private:
  std::atomic<T> v_{};
};

}  // namespace detail

/// @brief How a ValueTable initialises a cell the first time it is touched, and how many cells it
/// holds.
struct ValueTableConfig {
  /// @brief Q(s, a) starts uniform in [q_init_lo, q_init_hi) (the reference: U(0, 0.01)); equal
  /// ends give a constant.
  double q_init_lo = 0.0;
  /// @brief See q_init_lo.
  double q_init_hi = 0.0;
  /// @brief The initial values are a pure function of (seed, cell id, action), so they do not
  /// depend on which thread touches a cell first.
  std::uint64_t seed = 0;
  /// @brief The initial visit count of a cell and of each of its actions (the reference: 1).
  std::int32_t initial_visits = 1;
  /// @brief If set, every initial value of a cell is offset by this function of the cell's centre
  /// (UCT's UCTConfig::state_prior). It must be a pure function, safe to call concurrently, that
  /// does not throw and stays finite (the caller bounds it).
  std::function<double(const State&)> cell_prior{};
  /// @brief The most cells the table holds (limits::kMaxCells; 0: no cap). A write to a new cell
  /// of a full table first evicts the max_cells / 16 least recently written cells (at least one;
  /// ties to the lower id); an evicted cell reads as its initial values again
  /// (docs/models.md#planning-memory).
  std::int64_t max_cells = 0;
};

/// @brief A locked view of one cell, handed to `ValueTable::update()` callbacks.
struct CellView {
  /// @brief Q(s, a) for every action.
  std::span<double> q;
  /// @brief N(s, a): how often each action was backed up (UCT).
  std::span<std::int32_t> action_visits;
  /// @brief N(s): how often the cell was backed up (UCT).
  std::int32_t& visits;
  /// @brief A tag the owner may use (UCT: the model epoch the visit counts were last capped at).
  std::uint32_t& epoch;
};

/// @brief A read-only view of one cell, handed to `ValueTable::inspect()` callbacks.
struct ConstCellView {
  /// @brief Q(s, a) for every action.
  std::span<const double> q;
  /// @brief N(s, a).
  std::span<const std::int32_t> action_visits;
  /// @brief N(s).
  std::int32_t visits;
  /// @brief The owner's tag.
  std::uint32_t epoch;
};

/// @brief Action values over the cells of a StateSpace that were written, held sparsely (one
/// record per written cell in a hash index keyed by the cell's id) and guarded by StripedLocks.
///
/// The value function of the paper's planners (Hester, Quinlan & Stone, ICRA 2012, section III:
/// the planning thread writes it, the action thread reads the policy for the current state).
/// Memory grows with the cells written, not with the grid: a grid of 20 bins on each of 14
/// features (20^14 cells) costs nothing until a cell is written, and then one record (about 64
/// bytes plus 12 per action) and two index slots of 16 bytes. A cell is addressed by its
/// StateSpace id, never by a float vector (the reference keys its table by every distinct state
/// vector and grows ~70 MB/s on Mountain Car). An unwritten cell reads as its deterministic
/// initial values, computed on the fly, so reads never allocate.
///
/// With ValueTableConfig::max_cells > 0 the table holds at most that many cells: a write to a new
/// cell of a full table first evicts the max_cells / 16 least recently written cells (at least
/// one; "written": the last update(), ties to the lower id), which then read as their initial
/// values again. Evicted records are reused, so the memory of a capped table stays flat.
///
/// The paper guards each state with a lock that the action thread also takes; that lets a
/// low-priority planning thread, pre-empted while it holds the lock, stall the real-time action
/// thread (priority inversion). Here the policy read is wait-free instead: each record keeps,
/// beside its values, an atomic bitmask of its greedy actions (those within kTieTolerance of the
/// maximum) and the atomic index of its first maximum, both recomputed from the values and
/// stored (release) at the end of every update() of that cell, under its stripe. best_action()
/// and select_action() probe the index and load them (acquire) with no lock, validating the
/// record with its generation (a sequence count bumped when the record is evicted or reused); an
/// unwritten or evicted cell's summary is computed from its deterministic initial values. The
/// results and the draws from `rng` are those of random_max() / std::max_element over the values
/// the last completed update() left.
///
/// @par Thread safety
/// Thread-safe for `update()`, `inspect()` and every query. `update()`, `inspect()`, `value()`,
/// `read_values()` and `max_value()` lock the one stripe of the cell they touch (update() of a
/// new cell also the insert mutex, before the stripe); `best_action()` and `select_action()` are
/// wait-free (atomic loads and one atomic reader count, no lock, no allocation). Copying from a
/// table may run while it is used; construction, assignment, moving and destruction need
/// exclusive access to the table constructed, assigned, moved from or destroyed.
///
/// Lock order: the insert mutex of a table before a stripe of its locks_; a thread never holds
/// two stripes at once.
///
/// @code
/// ValueTable table(space, 3, {.q_init_lo = 0.0, .q_init_hi = 0.01, .seed = 7});
/// table.update(id, [&](CellView c) { c.q[a] += lr * (target - c.q[a]); });
/// Action a = table.best_action(id);
/// @endcode
class ValueTable {
 public:
  /// @brief The cells of a page in the checkpoint format (docs/checkpoints.md): save() groups the
  /// written cells by id / kPageCells.
  static constexpr std::int64_t kPageCells = 1024;
  /// @brief The largest number of actions a table holds (reads use stack buffers of this size,
  /// and the greedy set of a cell is a 64-bit mask, one bit per action).
  static constexpr int kMaxActions = 64;
  /// @brief Values within this distance of the maximum count as tied in select_action() (the
  /// reference's random_max_element).
  static constexpr double kTieTolerance = 1e-4;
  /// @brief A full table evicts max_cells / kEvictFraction cells at once (at least one).
  static constexpr std::int64_t kEvictFraction = 16;

  /// @brief A table for `num_actions` actions over the cells of `space`.
  /// @throws std::invalid_argument if num_actions is outside [1, kMaxActions], an init bound is
  /// not finite or q_init_hi < q_init_lo, initial_visits < 1, or max_cells is outside
  /// limits::kMaxCells.
  ValueTable(StateSpace space, int num_actions, ValueTableConfig cfg = {})
      : space_(std::move(space)),
        num_actions_(num_actions),
        cfg_(std::move(cfg)),
        store_(std::make_unique<Store>()) {
    if (num_actions_ < 1 || num_actions_ > kMaxActions) {
      throw std::invalid_argument("ValueTable: num_actions is " + std::to_string(num_actions_) +
                                  ", expected 1 to " + std::to_string(kMaxActions));
    }
    detail::check_limit(cfg_.q_init_lo, limits::kInitialValue, "q_init_lo", "ValueTable");
    detail::check_limit(cfg_.q_init_hi, limits::kInitialValue, "q_init_hi", "ValueTable");
    if (cfg_.q_init_hi < cfg_.q_init_lo) {
      throw std::invalid_argument("ValueTable: q_init_hi " + std::to_string(cfg_.q_init_hi) +
                                  " is below q_init_lo " + std::to_string(cfg_.q_init_lo));
    }
    if (cfg_.initial_visits < 1) {
      throw std::invalid_argument("ValueTable: initial_visits is " +
                                  std::to_string(cfg_.initial_visits) + ", expected at least 1");
    }
    detail::check_limit(cfg_.max_cells, limits::kMaxCells, "max_cells", "ValueTable");
    num_pages_ = space_.size() / kPageCells + (space_.size() % kPageCells != 0 ? 1 : 0);
    store_->current = std::make_unique<Index>(kMinIndexSlots);
    store_->index_bytes.store(static_cast<std::int64_t>(kMinIndexSlots * sizeof(Slot)),
                              std::memory_order_relaxed);
    store_->index.store(store_->current.get(), std::memory_order_seq_cst);
  }

  /// @brief An independent table with `other`'s cells (values, visit counts, tags, greedy
  /// summaries and write order). Each cell is copied whole under its stripe of `other`, so
  /// `other` may be updated and queried meanwhile (new cells wait for the copy): every cell of
  /// the copy then holds a state that cell had during the copy.
  ValueTable(const ValueTable& other) : ValueTable(other.space_, other.num_actions_, other.cfg_) {
    // The delegated constructor has completed, so a throw below runs the destructor.
    const std::lock_guard ins(other.store_->insert_mutex);
    for (const Record* src : other.store_->records) {
      const std::int64_t id = src->key.load(std::memory_order_relaxed);
      if (id == kNoKey) {
        continue;
      }
      std::lock_guard lk(other.locks_.mutex_for(static_cast<std::uint64_t>(id)));
      Record* dst = fresh_record(id);
      place(id, dst);
      const auto na = static_cast<std::size_t>(num_actions_);
      std::copy_n(src->q, na, dst->q);
      std::copy_n(src->action_visits, na, dst->action_visits);
      dst->visits = src->visits;
      dst->epoch = src->epoch;
      dst->written.store(src->written.load(std::memory_order_relaxed), std::memory_order_relaxed);
      dst->greedy.store(src->greedy.load(std::memory_order_relaxed), std::memory_order_relaxed);
      dst->first_max.store(src->first_max.load(std::memory_order_relaxed),
                           std::memory_order_relaxed);
    }
    store_->clock.store(other.store_->clock.load(std::memory_order_relaxed),
                        std::memory_order_relaxed);
    store_->evicted.store(other.store_->evicted.load(std::memory_order_relaxed),
                          std::memory_order_relaxed);
  }

  /// @brief Replaces this table by a copy of `other` (as the copy constructor). Needs exclusive
  /// access to this table; `other` may be in use.
  ValueTable& operator=(const ValueTable& other) {
    if (this != &other) {
      *this = ValueTable(other);
    }
    return *this;
  }

  /// @brief Takes over `other`'s cells; `other` is left empty (only destruction and assignment
  /// are valid). Not thread-safe: nothing may use either table meanwhile.
  ValueTable(ValueTable&& other) noexcept = default;

  /// @brief Frees this table's cells and takes over `other`'s, as the move constructor. Not
  /// thread-safe: nothing may use either table meanwhile.
  ValueTable& operator=(ValueTable&& other) noexcept = default;

  ~ValueTable() = default;

  /// @brief The grid the table covers.
  [[nodiscard]] const StateSpace& space() const { return space_; }

  /// @brief The number of actions.
  [[nodiscard]] int num_actions() const { return num_actions_; }

  /// @brief The number of grid cells (an upper bound on allocated_cells()).
  [[nodiscard]] std::int64_t size() const { return space_.size(); }

  /// @brief The most cells held (ValueTableConfig::max_cells; 0: no cap).
  [[nodiscard]] std::int64_t max_cells() const { return cfg_.max_cells; }

  /// @brief How many cells the table holds now (written and not evicted). Thread-safe.
  [[nodiscard]] std::int64_t allocated_cells() const {
    return store_->held.load(std::memory_order_relaxed);
  }

  /// @brief How many cells were evicted under the cap so far. Thread-safe.
  [[nodiscard]] std::int64_t evicted_cells() const {
    return store_->evicted.load(std::memory_order_relaxed);
  }

  /// @brief The bytes held by the cell records and the index. Thread-safe.
  [[nodiscard]] std::size_t memory_bytes() const {
    return static_cast<std::size_t>(store_->record_bytes.load(std::memory_order_relaxed)) +
           static_cast<std::size_t>(store_->index_bytes.load(std::memory_order_relaxed));
  }

  /// @brief The value an untouched cell starts with: a pure function of (seed, id, action), plus
  /// ValueTableConfig::cell_prior of the cell's centre when one is set.
  [[nodiscard]] double initial_value(std::int64_t id, Action a) const {
    return initial_base(id) + initial_noise(id, a);
  }

  /// @brief Runs `f(CellView)` on cell `id` under its stripe lock, creating its record if needed
  /// (evicting under the cap), and returns what `f` returns; then (still under the lock, also if
  /// `f` throws) republishes the cell's greedy actions for best_action()/select_action(). `f`
  /// must not lock anything or call back into the table.
  /// @throws std::out_of_range if id is outside [0, size()).
  template <class F>
  decltype(auto) update(std::int64_t id, F&& f) {
    check_id(id, "ValueTable::update");
    const auto na = static_cast<std::size_t>(num_actions_);
    for (;;) {
      Record* rec = find(id);
      if (rec == nullptr) {
        rec = insert(id);
      }
      std::unique_lock lk(locks_.mutex_for(static_cast<std::uint64_t>(id)));
      // Under the stripe of `id` the record cannot be evicted; it may have been between the
      // lookup and the lock, then look again.
      if (rec->key.load(std::memory_order_relaxed) != id) {
        continue;
      }
      rec->written.store(store_->clock.fetch_add(1, std::memory_order_relaxed) + 1,
                         std::memory_order_relaxed);
      // Destroyed before `lk`: the summary is stored after `f` and before the unlock.
      const Republish republish{rec, na};
      return std::forward<F>(f)(CellView{std::span<double>(rec->q, na),
                                         std::span<std::int32_t>(rec->action_visits, na),
                                         rec->visits, rec->epoch});
    }
  }

  /// @brief Runs `f(ConstCellView)` on a copy-free view of cell `id` under its stripe lock and
  /// returns what `f` returns; never allocates (an unwritten cell shows its initial values).
  /// @throws std::out_of_range if id is outside [0, size()).
  template <class F>
  decltype(auto) inspect(std::int64_t id, F&& f) const {
    check_id(id, "ValueTable::inspect");
    const auto na = static_cast<std::size_t>(num_actions_);
    std::lock_guard lk(locks_.mutex_for(static_cast<std::uint64_t>(id)));
    // Looked up under the lock: a record is this cell's if its key says so (it cannot change
    // under this stripe), and every completed write of the cell happened under this stripe
    // after its record entered the index.
    const Record* rec = find(id);
    if (rec != nullptr && rec->key.load(std::memory_order_relaxed) == id) {
      return std::forward<F>(f)(ConstCellView{std::span<const double>(rec->q, na),
                                              std::span<const std::int32_t>(rec->action_visits, na),
                                              rec->visits, rec->epoch});
    }
    std::array<double, kMaxActions> q{};
    std::array<std::int32_t, kMaxActions> nv{};
    initial_values(id, std::span<double>(q.data(), na));
    nv.fill(cfg_.initial_visits);
    return std::forward<F>(f)(ConstCellView{std::span<const double>(q.data(), na),
                                            std::span<const std::int32_t>(nv.data(), na),
                                            cfg_.initial_visits, 0U});
  }

  /// @brief Copies Q(id, ·) into `out` (size num_actions()).
  /// @throws std::out_of_range on a bad id; std::invalid_argument if out has the wrong size.
  void read_values(std::int64_t id, std::span<double> out) const {
    if (out.size() != static_cast<std::size_t>(num_actions_)) {
      throw std::invalid_argument("ValueTable::read_values: buffer holds " +
                                  std::to_string(out.size()) + " values, expected " +
                                  std::to_string(num_actions_));
    }
    inspect(id, [&](const ConstCellView& c) { std::copy(c.q.begin(), c.q.end(), out.begin()); });
  }

  /// @brief Q(id, a).
  /// @throws std::out_of_range on a bad id or action.
  [[nodiscard]] double value(std::int64_t id, Action a) const {
    detail::check_action(a, num_actions_, "ValueTable::value");
    return inspect(id, [&](const ConstCellView& c) { return c.q[static_cast<std::size_t>(a)]; });
  }

  /// @brief max_a Q(id, a).
  [[nodiscard]] double max_value(std::int64_t id) const {
    return inspect(
        id, [](const ConstCellView& c) { return *std::max_element(c.q.begin(), c.q.end()); });
  }

  /// @brief Whether the table holds a record of cell id (written and not evicted since). Another
  /// thread may write or evict it right after. Wait-free: no lock, no allocation.
  /// @throws std::out_of_range if id is outside [0, size()).
  [[nodiscard]] bool holds(std::int64_t id) const {
    check_id(id, "ValueTable::holds");
    std::uint64_t mask = 0;
    std::uint8_t first = 0;
    return published_summary(id, mask, first);
  }

  /// @brief The greedy action of cell id, ties to the lowest index (std::max_element over the
  /// values). Wait-free: no lock, no allocation.
  /// @throws std::out_of_range if id is outside [0, size()).
  [[nodiscard]] Action best_action(std::int64_t id) const {
    check_id(id, "ValueTable::best_action");
    std::uint64_t mask = 0;
    std::uint8_t first = 0;
    if (!published_summary(id, mask, first)) {
      return initial_summary(id).first;
    }
    return static_cast<Action>(first);
  }

  /// @brief A greedy action of cell id, uniformly among the actions within kTieTolerance of the
  /// maximum (the reference's random_max_element): the same action and the same draw as
  /// random_max() on the cell's values. Draws from `rng` only when there is a tie. Wait-free: no
  /// lock, no allocation.
  /// @throws std::out_of_range if id is outside [0, size()).
  [[nodiscard]] Action select_action(std::int64_t id, Rng& rng) const {
    return pick_from_mask(greedy_mask(id), rng);
  }

  /// @brief The greedy set of cell id as a bitmask (bit a set: Q(id, a) is within kTieTolerance
  /// of the maximum), as select_action() sees it. Wait-free.
  /// @throws std::out_of_range if id is outside [0, size()).
  [[nodiscard]] std::uint64_t greedy_mask(std::int64_t id) const {
    check_id(id, "ValueTable::greedy_mask");
    std::uint64_t mask = 0;
    std::uint8_t first = 0;
    if (!published_summary(id, mask, first)) {
      return initial_summary(id).second;
    }
    return mask;
  }

  /// @brief The bitmask of the indices whose value is within `tolerance` of the maximum (bit i:
  /// v[i] >= max - tolerance), the set random_max() picks from. v.size() must be at most 64.
  [[nodiscard]] static std::uint64_t max_mask(std::span<const double> v, double tolerance) {
    const double best = *std::max_element(v.begin(), v.end());
    std::uint64_t mask = 0;
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (v[i] >= best - tolerance) {
        mask |= std::uint64_t{1} << i;
      }
    }
    return mask;
  }

  /// @brief A uniform pick among the indices whose value is within `tolerance` of the maximum;
  /// draws from `rng` only when more than one qualifies.
  [[nodiscard]] static Action random_max(std::span<const double> v, double tolerance, Rng& rng) {
    const double best = *std::max_element(v.begin(), v.end());
    std::array<Action, kMaxActions> ties{};
    std::size_t n = 0;
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (v[i] >= best - tolerance) {
        ties[n++] = static_cast<Action>(i);
      }
    }
    return n == 1 ? ties[0] : ties[static_cast<std::size_t>(uniform_index(rng, n))];
  }

  /// @brief What random_max() returns on values whose max_mask() is `mask`, with the same draw:
  /// the lowest set bit if there is one, else the k-th set bit (ascending) for k =
  /// uniform_index(rng, popcount(mask)).
  /// @throws std::invalid_argument if mask is 0 (as uniform_index(rng, 0)).
  [[nodiscard]] static Action pick_from_mask(std::uint64_t mask, Rng& rng) {
    const auto n = static_cast<std::uint64_t>(std::popcount(mask));
    if (n != 1) {
      for (std::uint64_t k = uniform_index(rng, n); k > 0; --k) {
        mask &= mask - 1;  // clear the lowest set bit
      }
    }
    return static_cast<Action>(std::countr_zero(mask));
  }

  /// @brief Writes the cells held, grouped in pages of kPageCells ids: the number of pages, then
  /// per page its index and the cells that differ from their initial state (offset, values, visit
  /// counts, epoch; docs/checkpoints.md). Each cell is read under its stripe, so concurrent
  /// updates leave every cell whole; a consistent cut of the whole table needs the writers
  /// paused. New cells wait for the save.
  void save(BinaryWriter& w) const {
    const auto na = static_cast<std::size_t>(num_actions_);
    const std::lock_guard ins(store_->insert_mutex);
    std::vector<std::pair<std::int64_t, const Record*>> held;
    held.reserve(store_->records.size());
    for (const Record* rec : store_->records) {
      const std::int64_t id = rec->key.load(std::memory_order_relaxed);
      if (id != kNoKey) {
        held.emplace_back(id, rec);
      }
    }
    std::sort(held.begin(), held.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    std::size_t pages = 0;
    for (std::size_t i = 0; i < held.size(); ++i) {
      pages += i == 0 || held[i].first / kPageCells != held[i - 1].first / kPageCells;
    }
    w.size(pages);
    BinaryWriter cells;
    std::array<double, kMaxActions> init{};
    for (std::size_t i = 0; i < held.size();) {
      const std::int64_t p = held[i].first / kPageCells;
      w.i64(p);
      cells = BinaryWriter();
      std::size_t changed = 0;
      for (; i < held.size() && held[i].first / kPageCells == p; ++i) {
        const auto [id, rec] = held[i];
        // The cell's initial values, computed once (the prior is a pure function of the cell)
        // and before its stripe is taken.
        initial_values(id, std::span<double>(init.data(), na));
        std::lock_guard lk(locks_.mutex_for(static_cast<std::uint64_t>(id)));
        bool initial = rec->visits == cfg_.initial_visits && rec->epoch == 0U;
        for (std::size_t a = 0; initial && a < na; ++a) {
          initial =
              std::bit_cast<std::uint64_t>(rec->q[a]) == std::bit_cast<std::uint64_t>(init[a]) &&
              rec->action_visits[a] == cfg_.initial_visits;
        }
        if (initial) {
          continue;
        }
        ++changed;
        cells.u32(static_cast<std::uint32_t>(id - p * kPageCells));
        cells.f64s(std::span<const double>(rec->q, na));
        for (std::size_t a = 0; a < na; ++a) {
          cells.i32(rec->action_visits[a]);
        }
        cells.i32(rec->visits);
        cells.u32(rec->epoch);
      }
      w.size(changed);
      w.bytes(cells.data());
    }
  }

  /// @brief A table of this grid, action count and config holding what save() wrote (in id
  /// order; under a cap smaller than the cells saved the later ones evict the earlier).
  /// @throws CheckpointError on a page index or cell offset out of range or not increasing, a
  /// non-finite value, a visit count below 1, or truncation.
  [[nodiscard]] ValueTable loaded(BinaryReader& r) const {
    const auto na = static_cast<std::size_t>(num_actions_);
    const std::size_t cell_bytes = 4 + na * (sizeof(double) + 4) + 8;
    const std::size_t pages =
        r.count("value table pages", static_cast<std::uint64_t>(num_pages_), 16);
    ValueTable fresh(space_, num_actions_, cfg_);
    std::int64_t last = -1;
    std::array<double, kMaxActions> q{};
    std::array<std::int32_t, kMaxActions> nv{};
    for (std::size_t i = 0; i < pages; ++i) {
      const std::int64_t p = r.i64_in("value table page", last + 1, num_pages_ - 1);
      last = p;
      const std::int64_t cells_here = std::min(kPageCells, size() - p * kPageCells);
      const std::size_t n =
          r.count("value table cells", static_cast<std::uint64_t>(cells_here), cell_bytes);
      std::int64_t prev = -1;
      for (std::size_t k = 0; k < n; ++k) {
        const auto c = r.i64_in_u32("value table cell offset", prev + 1, cells_here - 1);
        prev = c;
        for (std::size_t a = 0; a < na; ++a) {
          q[a] = r.finite("value");
        }
        for (std::size_t a = 0; a < na; ++a) {
          nv[a] = r.i32_in("action visits", 1, std::numeric_limits<std::int32_t>::max());
        }
        const std::int32_t visits = r.i32_in("visits", 1, std::numeric_limits<std::int32_t>::max());
        const std::uint32_t epoch = r.u32("epoch");
        fresh.update(p * kPageCells + c, [&](CellView v) {
          std::copy_n(q.data(), na, v.q.begin());
          std::copy_n(nv.data(), na, v.action_visits.begin());
          v.visits = visits;
          v.epoch = epoch;
        });
      }
    }
    return fresh;
  }

 private:
  static constexpr std::int64_t kNoKey = -1;
  static constexpr std::size_t kMinIndexSlots = 64;
  static constexpr std::size_t kChunkRecords = 64;

  // One written cell. key, gen and the summary are atomics read with no lock; the rest is
  // guarded by the stripe of locks_ of the cell `key` names.
  struct Record {
    // atomic: the cell id this record holds, kNoKey while free; changed only under the insert
    // mutex and, when it leaves a cell, also under that cell's stripe.
    std::atomic<std::int64_t> key{kNoKey};
    // atomic: odd while the record is free or being assigned, bumped on every eviction and
    // assignment; a lock-free reader trusts a summary only when gen was even and unchanged
    // around its loads.
    std::atomic<std::uint64_t> gen{1};
    // atomic: max_mask(q, kTieTolerance); stored (release) under the cell's stripe by update(),
    // loaded (acquire) with no lock by select_action()/greedy_mask().
    std::atomic<std::uint64_t> greedy{0};
    // atomic (relaxed): the table's write clock at the last update() (the eviction order).
    std::atomic<std::uint64_t> written{0};
    // atomic: the first maximum of q; stored (release) under the cell's stripe by update(),
    // loaded (acquire) with no lock by best_action().
    std::atomic<std::uint8_t> first_max{0};
    // guarded by the cell's stripe of locks_
    std::int32_t visits = 0;
    // guarded by the cell's stripe of locks_
    std::uint32_t epoch = 0;
    // guarded by the cell's stripe of locks_ (arrays of num_actions in the record's chunk)
    double* q = nullptr;
    // guarded by the cell's stripe of locks_
    std::int32_t* action_visits = nullptr;
  };

  static_assert(std::atomic<std::uint64_t>::is_always_lock_free &&
                    std::atomic<std::int64_t>::is_always_lock_free &&
                    std::atomic<std::uint8_t>::is_always_lock_free,
                "the policy read must be wait-free");

  // kChunkRecords records and their value arrays, allocated together; freed with the table.
  struct Chunk {
    std::unique_ptr<Record[]> records;
    std::unique_ptr<double[]> q;
    std::unique_ptr<std::int32_t[]> action_visits;
  };

  // An open-addressing index (linear probing, power-of-two size) from cell id to record. A slot
  // never becomes empty again: an evicted cell's slot keeps its key with a null record (and may
  // be taken over by another key whose probe passes it), so no probe stops early.
  struct Slot {
    // atomic: kNoKey (empty) or a cell id; written only under the insert mutex (release).
    std::atomic<std::int64_t> key{kNoKey};
    // atomic: the record of `key`, or null (being inserted or evicted); written only under the
    // insert mutex (release).
    std::atomic<Record*> record{nullptr};
  };

  struct Index {
    explicit Index(std::size_t n) : mask(n - 1), slots(std::make_unique<Slot[]>(n)) {}

    [[nodiscard]] std::size_t home(std::int64_t id) const {
      return static_cast<std::size_t>(splitmix64(static_cast<std::uint64_t>(id))) & mask;
    }

    std::size_t mask;
    std::unique_ptr<Slot[]> slots;
  };

  // The mutable state, behind one pointer so that the table moves by value.
  struct Store {
    // Serialises insertions, evictions, index rebuilds, copies and saves.
    std::mutex insert_mutex;
    // atomic: the current index; replaced (seq_cst) only under insert_mutex; the one replaced
    // goes to `retired` until no lock-free reader can still hold it.
    std::atomic<Index*> index{nullptr};
    // atomic (seq_cst): the lock-free readers inside the index now (ReadGuard).
    mutable std::atomic<std::int64_t> readers{0};
    // guarded by insert_mutex: indexes replaced, freed once `readers` was seen at 0 after.
    std::vector<std::unique_ptr<Index>> retired;
    // guarded by insert_mutex: the owner of the current index (index == current.get()).
    std::unique_ptr<Index> current;
    // guarded by insert_mutex: every record ever allocated (records reach `free` on eviction).
    std::vector<Record*> records;
    // guarded by insert_mutex
    std::vector<Record*> free;
    // guarded by insert_mutex
    std::vector<Chunk> chunks;
    // guarded by insert_mutex: slots of the current index that are not empty.
    std::size_t used_slots = 0;
    // atomic (relaxed): statistics, written under insert_mutex.
    std::atomic<std::int64_t> held{0};
    std::atomic<std::int64_t> evicted{0};
    std::atomic<std::int64_t> record_bytes{0};
    std::atomic<std::int64_t> index_bytes{0};
    // atomic (relaxed): the write clock, one tick per update().
    std::atomic<std::uint64_t> clock{0};

    Store() = default;
    Store(const Store&) = delete;
    Store& operator=(const Store&) = delete;
    Store(Store&&) = delete;
    Store& operator=(Store&&) = delete;
    ~Store() = default;
  };

  // Counts a lock-free reader in the index for its lifetime (wait-free: two atomic adds).
  struct ReadGuard {
    explicit ReadGuard(const Store& s) : store(s) {
      store.readers.fetch_add(1, std::memory_order_seq_cst);
    }

    ReadGuard(const ReadGuard&) = delete;
    ReadGuard& operator=(const ReadGuard&) = delete;
    ReadGuard(ReadGuard&&) = delete;
    ReadGuard& operator=(ReadGuard&&) = delete;

    ~ReadGuard() { store.readers.fetch_sub(1, std::memory_order_seq_cst); }

    const Store& store;
  };

  // Recomputes and publishes the summary of one record when it goes out of scope (at the end of
  // update(), under the cell's stripe, also when the callback throws).
  struct Republish {
    Record* rec;
    std::size_t na;

    Republish(Record* r, std::size_t actions) : rec(r), na(actions) {}

    Republish(const Republish&) = delete;
    Republish& operator=(const Republish&) = delete;
    Republish(Republish&&) = delete;
    Republish& operator=(Republish&&) = delete;

    ~Republish() {
      const std::span<const double> q(rec->q, na);
      rec->greedy.store(max_mask(q, kTieTolerance), std::memory_order_release);
      rec->first_max.store(
          static_cast<std::uint8_t>(std::max_element(q.begin(), q.end()) - q.begin()),
          std::memory_order_release);
    }
  };

  // The record the index holds for `id`, or null. Lock-free; the record may be evicted right
  // after, so callers check its key (under the stripe) or its generation.
  [[nodiscard]] Record* find(std::int64_t id) const {
    const ReadGuard guard(*store_);
    const Index* ix = store_->index.load(std::memory_order_seq_cst);
    for (std::size_t i = ix->home(id);; i = (i + 1) & ix->mask) {
      const std::int64_t k = ix->slots[i].key.load(std::memory_order_acquire);
      if (k == kNoKey) {
        return nullptr;
      }
      if (k == id) {
        return ix->slots[i].record.load(std::memory_order_acquire);
      }
    }
  }

  // The greedy summary cell `id`'s record published, if it has one: false if the cell is not
  // held (then its initial values stand). Wait-free.
  bool published_summary(std::int64_t id, std::uint64_t& mask, std::uint8_t& first) const {
    const Record* rec = find(id);
    if (rec == nullptr) {
      return false;
    }
    const std::uint64_t g = rec->gen.load(std::memory_order_acquire);
    if ((g & 1U) != 0 || rec->key.load(std::memory_order_acquire) != id) {
      return false;
    }
    mask = rec->greedy.load(std::memory_order_acquire);
    first = rec->first_max.load(std::memory_order_acquire);
    // Evicted (and maybe reused) while we read: the cell reads as its initial values.
    return rec->gen.load(std::memory_order_acquire) == g;
  }

  // The record of `id`, created (or reused from an evicted one) if the index has none, evicting
  // under the cap first. Takes the insert mutex, then stripes one at a time.
  Record* insert(std::int64_t id) {
    Store& s = *store_;
    const std::lock_guard ins(s.insert_mutex);
    const Index* ix = s.current.get();
    for (std::size_t i = ix->home(id);; i = (i + 1) & ix->mask) {
      const std::int64_t k = ix->slots[i].key.load(std::memory_order_relaxed);
      if (k == kNoKey) {
        break;
      }
      if (k == id) {
        Record* rec = ix->slots[i].record.load(std::memory_order_relaxed);
        if (rec != nullptr) {
          return rec;  // another writer inserted it meanwhile
        }
        break;
      }
    }
    if (cfg_.max_cells > 0 && s.held.load(std::memory_order_relaxed) >= cfg_.max_cells) {
      evict(std::max<std::int64_t>(1, cfg_.max_cells / kEvictFraction));
    }
    Record* rec = fresh_record(id);
    place(id, rec);
    reclaim();
    return rec;
  }

  // Enters the assigned record `rec` of `id` (not in the index yet) into the index: in the slot
  // that already has the key, else the first evicted cell's slot on its probe, else the empty
  // slot that ends it (rebuilding a larger index first if that would fill half of it). Under
  // the insert mutex or with exclusive access.
  void place(std::int64_t id, Record* rec) {
    Store& s = *store_;
    Index* ix = s.current.get();
    std::size_t target = SIZE_MAX;
    std::size_t i = ix->home(id);
    for (;; i = (i + 1) & ix->mask) {
      const std::int64_t k = ix->slots[i].key.load(std::memory_order_relaxed);
      if (k == id) {
        target = i;
        break;
      }
      if (k == kNoKey) {
        break;
      }
      if (target == SIZE_MAX && ix->slots[i].record.load(std::memory_order_relaxed) == nullptr) {
        target = i;  // an evicted cell's slot, to take over
      }
    }
    if (target == SIZE_MAX) {
      if ((s.used_slots + 1) * 2 > ix->mask + 1) {
        rebuild();  // enters every held record, `rec` among them
        return;
      }
      target = i;
      ++s.used_slots;
    }
    // Key first: a reader that sees the key with a null record reads the initial values, which
    // the fresh record holds.
    ix->slots[target].key.store(id, std::memory_order_release);
    ix->slots[target].record.store(rec, std::memory_order_release);
  }

  // Assigns a free or new record to `id` with its initial values, counted as held; the caller
  // holds the insert mutex (or has exclusive access) and publishes it in the index. No reader
  // can reach the record under `id` before that.
  Record* fresh_record(std::int64_t id) {
    Store& s = *store_;
    const auto na = static_cast<std::size_t>(num_actions_);
    if (s.free.empty()) {
      Chunk chunk{std::make_unique<Record[]>(kChunkRecords),
                  std::make_unique<double[]>(kChunkRecords * na),
                  std::make_unique<std::int32_t[]>(kChunkRecords * na)};
      for (std::size_t c = kChunkRecords; c-- > 0;) {
        Record& r = chunk.records[c];
        r.q = &chunk.q[c * na];
        r.action_visits = &chunk.action_visits[c * na];
        s.records.push_back(&r);
        s.free.push_back(&r);
      }
      s.chunks.push_back(std::move(chunk));
      s.record_bytes.fetch_add(
          static_cast<std::int64_t>(sizeof(Chunk) +
                                    kChunkRecords * (sizeof(Record) + sizeof(void*) * 2 +
                                                     na * (sizeof(double) + sizeof(std::int32_t)))),
          std::memory_order_relaxed);
    }
    Record* rec = s.free.back();
    s.free.pop_back();
    {
      // The stripe of `id`: a writer that found a stale record of `id` checks its key under it.
      std::lock_guard lk(locks_.mutex_for(static_cast<std::uint64_t>(id)));
      initial_values(id, std::span<double>(rec->q, na));
      std::fill_n(rec->action_visits, na, cfg_.initial_visits);
      rec->visits = cfg_.initial_visits;
      rec->epoch = 0U;
      const auto [first, mask] = initial_summary(id);
      rec->greedy.store(mask, std::memory_order_relaxed);
      rec->first_max.store(static_cast<std::uint8_t>(first), std::memory_order_relaxed);
      rec->written.store(s.clock.load(std::memory_order_relaxed), std::memory_order_relaxed);
      rec->key.store(id, std::memory_order_release);
      rec->gen.fetch_add(1, std::memory_order_release);  // even: assigned
    }
    s.held.fetch_add(1, std::memory_order_relaxed);
    return rec;
  }

  // Evicts the `n` least recently written cells (ties to the lower id). Under the insert mutex.
  void evict(std::int64_t n) {
    Store& s = *store_;
    std::vector<std::pair<std::uint64_t, Record*>> order;
    order.reserve(s.records.size());
    for (Record* rec : s.records) {
      if (rec->key.load(std::memory_order_relaxed) != kNoKey) {
        order.emplace_back(rec->written.load(std::memory_order_relaxed), rec);
      }
    }
    const auto count = std::min(static_cast<std::size_t>(n), order.size());
    const auto older = [](const auto& a, const auto& b) {
      return a.first != b.first ? a.first < b.first
                                : a.second->key.load(std::memory_order_relaxed) <
                                      b.second->key.load(std::memory_order_relaxed);
    };
    std::nth_element(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(count), order.end(),
                     older);
    Index* ix = s.current.get();
    for (std::size_t v = 0; v < count; ++v) {
      Record* rec = order[v].second;
      const std::int64_t id = rec->key.load(std::memory_order_relaxed);
      for (std::size_t i = ix->home(id);; i = (i + 1) & ix->mask) {
        if (ix->slots[i].key.load(std::memory_order_relaxed) == id) {
          ix->slots[i].record.store(nullptr, std::memory_order_release);
          break;
        }
      }
      {
        std::lock_guard lk(locks_.mutex_for(static_cast<std::uint64_t>(id)));
        rec->gen.fetch_add(1, std::memory_order_release);  // odd: free
        rec->key.store(kNoKey, std::memory_order_release);
      }
      s.free.push_back(rec);
    }
    s.held.fetch_sub(static_cast<std::int64_t>(count), std::memory_order_relaxed);
    s.evicted.fetch_add(static_cast<std::int64_t>(count), std::memory_order_relaxed);
  }

  // Replaces the index by one of four times the held cells (at least kMinIndexSlots) holding
  // only them; the old one is retired. Under the insert mutex.
  void rebuild() {
    Store& s = *store_;
    std::size_t held = 0;
    for (const Record* rec : s.records) {
      held += rec->key.load(std::memory_order_relaxed) != kNoKey;
    }
    const std::size_t n = std::max(kMinIndexSlots, std::bit_ceil(held * 4));
    auto fresh = std::make_unique<Index>(n);
    for (Record* rec : s.records) {
      const std::int64_t id = rec->key.load(std::memory_order_relaxed);
      if (id == kNoKey) {
        continue;
      }
      std::size_t i = fresh->home(id);
      while (fresh->slots[i].key.load(std::memory_order_relaxed) != kNoKey) {
        i = (i + 1) & fresh->mask;
      }
      fresh->slots[i].key.store(id, std::memory_order_relaxed);
      fresh->slots[i].record.store(rec, std::memory_order_relaxed);
    }
    s.used_slots = held;
    s.index_bytes.store(static_cast<std::int64_t>(n * sizeof(Slot)), std::memory_order_relaxed);
    s.index.store(fresh.get(), std::memory_order_seq_cst);  // publishes the slots written above
    s.retired.push_back(std::move(s.current));
    s.current = std::move(fresh);
  }

  // Frees the retired indexes once no lock-free reader is inside one: a reader that entered
  // after the replacing store (seq_cst) sees the new index. Under the insert mutex.
  void reclaim() {
    Store& s = *store_;
    if (!s.retired.empty() && s.readers.load(std::memory_order_seq_cst) == 0) {
      s.retired.clear();
    }
  }

  // The part of cell `id`'s initial values all its actions share: the prior of its centre.
  [[nodiscard]] double initial_base(std::int64_t id) const {
    return cfg_.cell_prior ? cfg_.cell_prior(space_.center(id)) : 0.0;
  }

  // The per-action part: U(q_init_lo, q_init_hi), a pure function of (seed, id, action).
  [[nodiscard]] double initial_noise(std::int64_t id, Action a) const {
    if (cfg_.q_init_hi == cfg_.q_init_lo) {
      return cfg_.q_init_lo;
    }
    const auto key = static_cast<std::uint64_t>(id) * static_cast<std::uint64_t>(num_actions_) +
                     static_cast<std::uint64_t>(a);
    const double u = static_cast<double>(derive_seed(cfg_.seed, key) >> 11U) * 0x1.0p-53;  // [0, 1)
    return cfg_.q_init_lo + (cfg_.q_init_hi - cfg_.q_init_lo) * u;
  }

  // Q(id, .) of an untouched cell into q[0, num_actions).
  void initial_values(std::int64_t id, std::span<double> q) const {
    const double base = initial_base(id);
    for (std::size_t a = 0; a < q.size(); ++a) {
      q[a] = base + initial_noise(id, static_cast<Action>(a));
    }
  }

  // (first maximum, greedy mask) of an untouched cell's initial values: pure, no lock.
  [[nodiscard]] std::pair<Action, std::uint64_t> initial_summary(std::int64_t id) const {
    std::array<double, kMaxActions> q{};
    const auto na = static_cast<std::size_t>(num_actions_);
    initial_values(id, std::span<double>(q.data(), na));
    const std::span<const double> v(q.data(), na);
    return {static_cast<Action>(std::max_element(v.begin(), v.end()) - v.begin()),
            max_mask(v, kTieTolerance)};
  }

  void check_id(std::int64_t id, const char* where) const {
    if (id < 0 || id >= size()) {
      throw std::out_of_range(std::string(where) + ": cell id " + std::to_string(id) +
                              " is outside [0, " + std::to_string(size()) + ")");
    }
  }

  // space_, num_actions_, cfg_ and num_pages_: set at construction (or by a move or an
  // assignment, with exclusive access), read-only after, so any thread reads them without a lock.
  StateSpace space_;
  int num_actions_;
  ValueTableConfig cfg_;
  std::int64_t num_pages_ = 0;
  // Thread-safe as Store says (its insert mutex, atomics and the stripes below).
  std::unique_ptr<Store> store_;
  // Guards the non-atomic fields of every record (cell id -> stripe) and serialises the writers
  // of each record's atomic summary.
  StripedLocks locks_;
};

}  // namespace rtmba
