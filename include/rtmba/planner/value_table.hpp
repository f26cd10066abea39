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

/// @brief How a ValueTable initialises a cell the first time it is touched.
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

/// @brief Dense action values over the cells of a StateSpace, allocated lazily in pages of
/// kPageCells cells and guarded by StripedLocks.
///
/// The value function of the paper's planners (Hester, Quinlan & Stone, ICRA 2012, section III:
/// the planning thread writes it, the action thread reads the policy for the current state).
/// Memory is bounded by the grid: a cell is addressed by its StateSpace id, never by a float
/// vector (the reference keys its table by every distinct state vector and grows ~70 MB/s on
/// Mountain Car). Pages are created on the first write to one of their cells and published with
/// an atomic pointer, so reads never allocate; an untouched cell reads as its deterministic
/// initial values.
///
/// The paper guards each state with a lock that the action thread also takes; that lets a
/// low-priority planning thread, pre-empted while it holds the lock, stall the real-time action
/// thread (priority inversion). Here the policy read is wait-free instead: each allocated cell
/// keeps, beside its values, an atomic bitmask of its greedy actions (those within kTieTolerance
/// of the maximum) and the atomic index of its first maximum, both recomputed from the values and
/// stored (release) at the end of every update() of that cell, under its stripe. best_action()
/// and select_action() load them (acquire) with no lock; an untouched cell's summary is computed
/// from its deterministic initial values. The results and the draws from `rng` are those of
/// random_max() / std::max_element over the values the last completed update() left.
///
/// @par Thread safety
/// Thread-safe for `update()`, `inspect()` and every query. `update()`, `inspect()`, `value()`,
/// `read_values()` and `max_value()` lock the one stripe of the cell they touch; `best_action()`
/// and `select_action()` are wait-free (atomic loads, no lock, no allocation). Copying from a
/// table locks one stripe at a time and may run while it is used; construction, assignment,
/// moving and destruction need exclusive access to the table constructed, assigned, moved from or
/// destroyed.
///
/// @code
/// ValueTable table(space, 3, {.q_init_lo = 0.0, .q_init_hi = 0.01, .seed = 7});
/// table.update(id, [&](CellView c) { c.q[a] += lr * (target - c.q[a]); });
/// Action a = table.best_action(id);
/// @endcode
class ValueTable {
 public:
  /// @brief The number of cells per lazily allocated page.
  static constexpr std::int64_t kPageCells = 1024;
  /// @brief The largest number of actions a table holds (reads use stack buffers of this size,
  /// and the greedy set of a cell is a 64-bit mask, one bit per action).
  static constexpr int kMaxActions = 64;
  /// @brief The largest number of pages (so the page directory stays small): 2^24 pages of
  /// kPageCells cells.
  static constexpr std::int64_t kMaxPages = std::int64_t{1} << 24;
  /// @brief Values within this distance of the maximum count as tied in select_action() (the
  /// reference's random_max_element).
  static constexpr double kTieTolerance = 1e-4;

  /// @brief A table for `num_actions` actions over the cells of `space`.
  /// @throws std::invalid_argument if num_actions is outside [1, kMaxActions], the grid needs more
  /// than kMaxPages pages, an init bound is not finite or q_init_hi < q_init_lo, or
  /// initial_visits < 1.
  ValueTable(StateSpace space, int num_actions, ValueTableConfig cfg = {})
      : space_(std::move(space)), num_actions_(num_actions), cfg_(std::move(cfg)) {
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
    num_pages_ = (space_.size() + kPageCells - 1) / kPageCells;
    if (num_pages_ > kMaxPages) {
      throw std::invalid_argument("ValueTable: the grid has " + std::to_string(space_.size()) +
                                  " cells, more than the limit of " +
                                  std::to_string(kMaxPages * kPageCells));
    }
    pages_ = std::make_unique<std::atomic<Page*>[]>(static_cast<std::size_t>(num_pages_));
    for (std::int64_t p = 0; p < num_pages_; ++p) {
      pages_[static_cast<std::size_t>(p)].store(nullptr, std::memory_order_relaxed);
    }
  }

  /// @brief An independent table with `other`'s values, visit counts, tags and greedy summaries.
  /// Each cell is copied whole under its stripe of `other`, so `other` may be updated and queried
  /// meanwhile: every cell of the copy then holds a state that cell had during the copy.
  ValueTable(const ValueTable& other) : ValueTable(other.space_, other.num_actions_, other.cfg_) {
    // The delegated constructor has completed, so a throw below runs the destructor.
    for (std::int64_t p = 0; p < num_pages_; ++p) {
      const Page* src = other.published_page(p * kPageCells);
      if (src != nullptr) {
        pages_[static_cast<std::size_t>(p)].store(other.copy_page(p, *src).release(),
                                                  std::memory_order_relaxed);
        allocated_pages_.fetch_add(1, std::memory_order_relaxed);
      }
    }
  }

  /// @brief Replaces this table by a copy of `other` (as the copy constructor). Needs exclusive
  /// access to this table; `other` may be in use.
  ValueTable& operator=(const ValueTable& other) {
    if (this != &other) {
      *this = ValueTable(other);
    }
    return *this;
  }

  /// @brief Takes over `other`'s pages; `other` is left empty (only destruction and assignment
  /// are valid). Not thread-safe: nothing may use either table meanwhile.
  ValueTable(ValueTable&& other) noexcept
      : space_(std::move(other.space_)),
        num_actions_(other.num_actions_),
        cfg_(std::move(other.cfg_)),
        num_pages_(std::exchange(other.num_pages_, 0)),
        pages_(std::move(other.pages_)),
        allocated_pages_(other.allocated_pages_.exchange(0, std::memory_order_relaxed)) {}

  /// @brief Frees this table's pages and takes over `other`'s, as the move constructor. Not
  /// thread-safe: nothing may use either table meanwhile.
  ValueTable& operator=(ValueTable&& other) noexcept {
    if (this != &other) {
      free_pages();
      space_ = std::move(other.space_);
      num_actions_ = other.num_actions_;
      cfg_ = std::move(other.cfg_);
      num_pages_ = std::exchange(other.num_pages_, 0);
      pages_ = std::move(other.pages_);
      allocated_pages_.store(other.allocated_pages_.exchange(0, std::memory_order_relaxed),
                             std::memory_order_relaxed);
    }
    return *this;
  }

  ~ValueTable() { free_pages(); }

  /// @brief The grid the table covers.
  [[nodiscard]] const StateSpace& space() const { return space_; }

  /// @brief The number of actions.
  [[nodiscard]] int num_actions() const { return num_actions_; }

  /// @brief The number of grid cells (an upper bound on allocated_cells()).
  [[nodiscard]] std::int64_t size() const { return space_.size(); }

  /// @brief How many cells have storage (whole pages, never more than size()). Thread-safe.
  [[nodiscard]] std::int64_t allocated_cells() const {
    return std::min(allocated_pages_.load(std::memory_order_relaxed) * kPageCells, size());
  }

  /// @brief The bytes held by allocated pages. Thread-safe.
  [[nodiscard]] std::size_t memory_bytes() const {
    const auto pages = static_cast<std::size_t>(allocated_pages_.load(std::memory_order_relaxed));
    return pages * page_bytes() + static_cast<std::size_t>(num_pages_) * sizeof(void*);
  }

  /// @brief The value an untouched cell starts with: a pure function of (seed, id, action), plus
  /// ValueTableConfig::cell_prior of the cell's centre when one is set.
  [[nodiscard]] double initial_value(std::int64_t id, Action a) const {
    return initial_base(id) + initial_noise(id, a);
  }

  /// @brief Runs `f(CellView)` on cell `id` under its stripe lock, allocating its page if needed,
  /// and returns what `f` returns; then (still under the lock, also if `f` throws) republishes
  /// the cell's greedy actions for best_action()/select_action(). `f` must not lock anything or
  /// call back into the table.
  /// @throws std::out_of_range if id is outside [0, size()).
  template <class F>
  decltype(auto) update(std::int64_t id, F&& f) {
    check_id(id, "ValueTable::update");
    Page* page = ensure_page(id / kPageCells);
    const auto off = static_cast<std::size_t>(id % kPageCells);
    const auto na = static_cast<std::size_t>(num_actions_);
    std::lock_guard lk(locks_.mutex_for(static_cast<std::uint64_t>(id)));
    // Destroyed before `lk`: the summary is stored after `f` and before the unlock.
    const Republish republish{page, off, na};
    return std::forward<F>(f)(CellView{std::span<double>(&page->q[off * na], na),
                                       std::span<std::int32_t>(&page->action_visits[off * na], na),
                                       page->visits[off], page->epoch[off]});
  }

  /// @brief Runs `f(ConstCellView)` on a copy-free view of cell `id` under its stripe lock and
  /// returns what `f` returns; never allocates (an untouched cell shows its initial values).
  /// @throws std::out_of_range if id is outside [0, size()).
  template <class F>
  decltype(auto) inspect(std::int64_t id, F&& f) const {
    check_id(id, "ValueTable::inspect");
    const auto na = static_cast<std::size_t>(num_actions_);
    const auto off = static_cast<std::size_t>(id % kPageCells);
    std::lock_guard lk(locks_.mutex_for(static_cast<std::uint64_t>(id)));
    // Loaded under the lock: a page published after this load still holds the initial values
    // for this cell until someone writes it, and writes take this same lock.
    const Page* page =
        pages_[static_cast<std::size_t>(id / kPageCells)].load(std::memory_order_acquire);
    if (page != nullptr) {
      return std::forward<F>(f)(
          ConstCellView{std::span<const double>(&page->q[off * na], na),
                        std::span<const std::int32_t>(&page->action_visits[off * na], na),
                        page->visits[off], page->epoch[off]});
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

  /// @brief The greedy action of cell id, ties to the lowest index (std::max_element over the
  /// values). Wait-free: no lock, no allocation.
  /// @throws std::out_of_range if id is outside [0, size()).
  [[nodiscard]] Action best_action(std::int64_t id) const {
    check_id(id, "ValueTable::best_action");
    const Page* page = published_page(id);
    if (page == nullptr) {
      return initial_summary(id).first;
    }
    return static_cast<Action>(
        page->first_max[static_cast<std::size_t>(id % kPageCells)].load(std::memory_order_acquire));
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
    const Page* page = published_page(id);
    if (page == nullptr) {
      return initial_summary(id).second;
    }
    return page->greedy[static_cast<std::size_t>(id % kPageCells)].load(std::memory_order_acquire);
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

  /// @brief Writes every allocated page: its index, then the cells that differ from their
  /// initial state (offset, values, visit counts, epoch; docs/checkpoints.md). Each cell is read
  /// under its stripe, so concurrent updates leave every cell whole; a consistent cut of the
  /// whole table needs the writers paused.
  void save(BinaryWriter& w) const {
    const auto na = static_cast<std::size_t>(num_actions_);
    std::int64_t pages = 0;
    for (std::int64_t p = 0; p < num_pages_; ++p) {
      pages += pages_[static_cast<std::size_t>(p)].load(std::memory_order_acquire) != nullptr;
    }
    w.size(static_cast<std::size_t>(pages));
    BinaryWriter cells;
    std::array<double, kMaxActions> init{};
    for (std::int64_t p = 0; p < num_pages_; ++p) {
      const Page* page = pages_[static_cast<std::size_t>(p)].load(std::memory_order_acquire);
      if (page == nullptr) {
        continue;
      }
      w.i64(p);
      cells = BinaryWriter();
      std::size_t changed = 0;
      for (std::size_t c = 0; c < static_cast<std::size_t>(kPageCells); ++c) {
        const std::int64_t id = p * kPageCells + static_cast<std::int64_t>(c);
        if (id >= size()) {
          break;
        }
        // The cell's initial values, computed once (the prior is a pure function of the cell)
        // and before its stripe is taken.
        initial_values(id, std::span<double>(init.data(), na));
        std::lock_guard lk(locks_.mutex_for(static_cast<std::uint64_t>(id)));
        bool initial = page->visits[c] == cfg_.initial_visits && page->epoch[c] == 0U;
        for (std::size_t a = 0; initial && a < na; ++a) {
          initial = std::bit_cast<std::uint64_t>(page->q[c * na + a]) ==
                        std::bit_cast<std::uint64_t>(init[a]) &&
                    page->action_visits[c * na + a] == cfg_.initial_visits;
        }
        if (initial) {
          continue;
        }
        ++changed;
        cells.u32(static_cast<std::uint32_t>(c));
        cells.f64s(std::span<const double>(&page->q[c * na], na));
        for (std::size_t a = 0; a < na; ++a) {
          cells.i32(page->action_visits[c * na + a]);
        }
        cells.i32(page->visits[c]);
        cells.u32(page->epoch[c]);
      }
      w.size(changed);
      w.bytes(cells.data());
    }
  }

  /// @brief A table of this grid, action count and config holding what save() wrote.
  /// @throws CheckpointError on a page index or cell offset out of range or not increasing, a
  /// non-finite value, a visit count below 1, or truncation.
  [[nodiscard]] ValueTable loaded(BinaryReader& r) const {
    const auto na = static_cast<std::size_t>(num_actions_);
    const std::size_t cell_bytes = 4 + na * (sizeof(double) + 4) + 8;
    const std::size_t pages =
        r.count("value table pages", static_cast<std::uint64_t>(num_pages_), 16);
    ValueTable fresh(space_, num_actions_, cfg_);
    std::int64_t last = -1;
    for (std::size_t i = 0; i < pages; ++i) {
      const std::int64_t p = r.i64_in("value table page", last + 1, num_pages_ - 1);
      last = p;
      Page* page = fresh.ensure_page(p);  // the initial values of every cell
      const std::int64_t cells_here = std::min(kPageCells, size() - p * kPageCells);
      const std::size_t n =
          r.count("value table cells", static_cast<std::uint64_t>(cells_here), cell_bytes);
      std::int64_t prev = -1;
      for (std::size_t k = 0; k < n; ++k) {
        const auto c = static_cast<std::size_t>(
            r.i64_in_u32("value table cell offset", prev + 1, cells_here - 1));
        prev = static_cast<std::int64_t>(c);
        for (std::size_t a = 0; a < na; ++a) {
          page->q[c * na + a] = r.finite("value");
        }
        for (std::size_t a = 0; a < na; ++a) {
          page->action_visits[c * na + a] =
              r.i32_in("action visits", 1, std::numeric_limits<std::int32_t>::max());
        }
        page->visits[c] = r.i32_in("visits", 1, std::numeric_limits<std::int32_t>::max());
        page->epoch[c] = r.u32("epoch");
        const std::span<const double> q(&page->q[c * na], na);
        page->greedy[c].store(max_mask(q, kTieTolerance), std::memory_order_relaxed);
        page->first_max[c].store(
            static_cast<std::uint8_t>(std::max_element(q.begin(), q.end()) - q.begin()),
            std::memory_order_relaxed);
      }
    }
    return fresh;
  }

 private:
  struct Page {
    // guarded by the cell's stripe of locks_ (cell id -> StripedLocks::stripe(id))
    std::unique_ptr<double[]> q;
    // guarded by the cell's stripe of locks_
    std::unique_ptr<std::int32_t[]> action_visits;
    // guarded by the cell's stripe of locks_
    std::unique_ptr<std::int32_t[]> visits;
    // guarded by the cell's stripe of locks_
    std::unique_ptr<std::uint32_t[]> epoch;
    // atomic: max_mask(q, kTieTolerance) of each cell; stored (release) only under the cell's
    // stripe by update(), loaded (acquire) with no lock by select_action()/greedy_mask().
    std::unique_ptr<std::atomic<std::uint64_t>[]> greedy;
    // atomic: the first maximum of q of each cell; stored (release) only under the cell's stripe
    // by update(), loaded (acquire) with no lock by best_action().
    std::unique_ptr<std::atomic<std::uint8_t>[]> first_max;
  };

  static_assert(std::atomic<std::uint64_t>::is_always_lock_free &&
                    std::atomic<std::uint8_t>::is_always_lock_free,
                "the policy read must be wait-free");

  // Recomputes and publishes the summary of one cell when it goes out of scope (at the end of
  // update(), under the cell's stripe, also when the callback throws).
  struct Republish {
    Page* page;
    std::size_t off;
    std::size_t na;

    Republish(Page* p, std::size_t cell, std::size_t actions) : page(p), off(cell), na(actions) {}

    Republish(const Republish&) = delete;
    Republish& operator=(const Republish&) = delete;
    Republish(Republish&&) = delete;
    Republish& operator=(Republish&&) = delete;

    ~Republish() {
      const std::span<const double> q(&page->q[off * na], na);
      page->greedy[off].store(max_mask(q, kTieTolerance), std::memory_order_release);
      page->first_max[off].store(
          static_cast<std::uint8_t>(std::max_element(q.begin(), q.end()) - q.begin()),
          std::memory_order_release);
    }
  };

  [[nodiscard]] std::size_t page_bytes() const {
    const auto cells = static_cast<std::size_t>(kPageCells);
    const auto na = static_cast<std::size_t>(num_actions_);
    return sizeof(Page) + cells * na * (sizeof(double) + sizeof(std::int32_t)) +
           cells * (sizeof(std::int32_t) + sizeof(std::uint32_t) +
                    sizeof(std::atomic<std::uint64_t>) + sizeof(std::atomic<std::uint8_t>));
  }

  // The page of cell `id`, or null if none is published yet (then the cell holds its initial
  // values). Lock-free; the acquire pairs with the release CAS of ensure_page(), so the page's
  // initial contents are visible. Pages are freed only by the destructor.
  [[nodiscard]] const Page* published_page(std::int64_t id) const {
    return pages_[static_cast<std::size_t>(id / kPageCells)].load(std::memory_order_acquire);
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

  // A page with its arrays allocated but not initialised.
  [[nodiscard]] std::unique_ptr<Page> allocate_page() const {
    auto page = std::make_unique<Page>();
    const auto cells = static_cast<std::size_t>(kPageCells);
    const auto na = static_cast<std::size_t>(num_actions_);
    page->q = std::make_unique<double[]>(cells * na);
    page->action_visits = std::make_unique<std::int32_t[]>(cells * na);
    page->visits = std::make_unique<std::int32_t[]>(cells);
    page->epoch = std::make_unique<std::uint32_t[]>(cells);
    page->greedy = std::make_unique<std::atomic<std::uint64_t>[]>(cells);
    page->first_max = std::make_unique<std::atomic<std::uint8_t>[]>(cells);
    return page;
  }

  // A copy of page `p` of this table (`src`), each cell read under its stripe. The copy is
  // private to the caller until it publishes it, so its atomics are written relaxed.
  [[nodiscard]] std::unique_ptr<Page> copy_page(std::int64_t p, const Page& src) const {
    std::unique_ptr<Page> page = allocate_page();
    const auto na = static_cast<std::size_t>(num_actions_);
    for (std::size_t c = 0; c < static_cast<std::size_t>(kPageCells); ++c) {
      const std::int64_t id = p * kPageCells + static_cast<std::int64_t>(c);
      std::lock_guard lk(locks_.mutex_for(static_cast<std::uint64_t>(id)));
      std::copy_n(&src.q[c * na], na, &page->q[c * na]);
      std::copy_n(&src.action_visits[c * na], na, &page->action_visits[c * na]);
      page->visits[c] = src.visits[c];
      page->epoch[c] = src.epoch[c];
      page->greedy[c].store(src.greedy[c].load(std::memory_order_relaxed),
                            std::memory_order_relaxed);
      page->first_max[c].store(src.first_max[c].load(std::memory_order_relaxed),
                               std::memory_order_relaxed);
    }
    return page;
  }

  void free_pages() noexcept {
    for (std::int64_t p = 0; p < num_pages_; ++p) {
      delete pages_[static_cast<std::size_t>(p)].load(std::memory_order_relaxed);
    }
  }

  // Lock-free publication: a page is fully initialised before the release CAS makes it visible.
  Page* ensure_page(std::int64_t p) {
    std::atomic<Page*>& slot = pages_[static_cast<std::size_t>(p)];
    Page* page = slot.load(std::memory_order_acquire);
    if (page != nullptr) {
      return page;
    }
    std::unique_ptr<Page> fresh = allocate_page();
    const auto cells = static_cast<std::size_t>(kPageCells);
    const auto na = static_cast<std::size_t>(num_actions_);
    for (std::size_t c = 0; c < cells; ++c) {
      const std::int64_t id = p * kPageCells + static_cast<std::int64_t>(c);
      if (id < size()) {
        initial_values(id, std::span<double>(&fresh->q[c * na], na));
      }
      for (std::size_t a = 0; a < na; ++a) {
        fresh->action_visits[c * na + a] = cfg_.initial_visits;
      }
      fresh->visits[c] = cfg_.initial_visits;
      fresh->epoch[c] = 0U;
      // Relaxed: nobody else sees the page before the release CAS below publishes it.
      const auto [first, mask] =
          id < size() ? initial_summary(id) : std::pair<Action, std::uint64_t>{0, 1};
      fresh->greedy[c].store(mask, std::memory_order_relaxed);
      fresh->first_max[c].store(static_cast<std::uint8_t>(first), std::memory_order_relaxed);
    }
    Page* expected = nullptr;
    if (slot.compare_exchange_strong(expected, fresh.get(), std::memory_order_acq_rel,
                                     std::memory_order_acquire)) {
      allocated_pages_.fetch_add(1, std::memory_order_relaxed);
      return fresh.release();
    }
    return expected;  // another thread published first; ours is freed
  }

  // space_, num_actions_, cfg_ and num_pages_: set at construction (or by a move or an
  // assignment, with exclusive access), read-only after, so any thread reads them without a lock.
  StateSpace space_;
  int num_actions_;
  ValueTableConfig cfg_;
  std::int64_t num_pages_ = 0;
  // atomic: each slot is written once (null -> page), by a release CAS in ensure_page() or by the
  // copy constructor before the table is shared, and loaded with acquire by every reader, with or
  // without a lock; a page lives until the destructor or an assignment (both with exclusive
  // access). The cells of a page are guarded as Page says.
  std::unique_ptr<std::atomic<Page*>[]> pages_;
  // atomic (relaxed): a statistic, incremented once per published page.
  std::atomic<std::int64_t> allocated_pages_{0};
  // Guards the non-atomic fields of every cell (cell id -> stripe) and serialises the writers of
  // each cell's atomic summary.
  StripedLocks locks_;
};

}  // namespace rtmba
