#pragma once
// Per-thread result vectors inside an OpenMP parallel region.
//
// Why: the passes that collect a variable number of results per thread (pair-list runs, contact events, the
// transfer's work list, broken bridges) keep one std::vector per thread in a member array, so that their
// storage is reused from step to step. The vector objects of that array lie next to each other, and every
// push_back writes the object's end pointer: two threads pushing at once wrote the same cache line, which
// moved between the cores at every push (measured on the pair-list search: 2.14 s at two threads against
// 1.65 s at one, 0.95 s with the vectors borrowed; docs/performance.md "Threads: false sharing").
// Borrowed moves the thread's vector onto its own stack for the region (a swap, no copy or allocation)
// and gives it back at the end of the scope.
namespace granulate::dem {

template <class V>
class Borrowed {
 public:
  explicit Borrowed(V& slot) : slot_(slot) { v_.swap(slot_); }
  ~Borrowed() { v_.swap(slot_); }
  Borrowed(const Borrowed&) = delete;
  Borrowed& operator=(const Borrowed&) = delete;
  V& get() { return v_; }

 private:
  V& slot_;
  V v_;
};

}  // namespace granulate::dem
