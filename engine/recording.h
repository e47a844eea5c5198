// What the command buffer being recorded uses, so that device memory can be reused within it.
// A device storage that dies while recorded commands still use it goes back to its pool at once:
// a training step is one command buffer, and without reuse every intermediate and gradient of the
// step would stay allocated until the submit. A storage later carved out of such memory is
// "aliased": its first command must come after a barrier (the dead storage's commands may not
// have run yet), and the host must not write it directly before the submit.
#pragma once

#include <cstdint>
#include <map>
#include <mutex>
#include <unordered_set>
#include <vector>

#include "engine/memory.h"

namespace kp {

class Recording {
 public:
  // A recorded command reads or writes storage `id`.
  void use(std::uint64_t id);
  // Storage `id` with memory `a` is being freed: remembered when recorded commands still use it.
  void retire(std::uint64_t id, const MemoryPool::Allocation& a);
  // A new storage: true (and remembered) when its memory overlaps a retired storage's.
  bool adopt(std::uint64_t id, const MemoryPool::Allocation& a);
  // Recorded commands use the storage, or its memory was in use earlier in the recording.
  bool busy(std::uint64_t id) const;
  // The command buffer was submitted and finished: nothing is in use any more.
  void clear();

  // The race check's address book: storage `id` lives at device addresses [address, address +
  // bytes) until it is retired. owner(): the live storage holding `address`, 0 for none.
  void live(std::uint64_t id, std::uint64_t address, std::uint64_t bytes);
  std::uint64_t owner(std::uint64_t address) const;

 private:
  struct Range {
    const MemoryPool::Block* block;
    std::uint64_t begin, end;
  };
  mutable std::mutex mutex_;  // storages may die on any thread
  std::unordered_set<std::uint64_t> used_, aliased_;
  std::vector<Range> retired_;
  struct Live {
    std::uint64_t end, id;
  };
  std::map<std::uint64_t, Live> live_;  // by first address
};

}  // namespace kp
