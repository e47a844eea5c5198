#include "engine/storage.h"

namespace kp {

Storage::Storage(std::shared_ptr<MemoryPool> pool, std::size_t bytes, Context* ctx, std::uint64_t id,
                 std::shared_ptr<Recording> recording)
    : pool_(std::move(pool)),
      alloc_(pool_->allocate(bytes)),
      bytes_(bytes),
      ctx_(ctx),
      id_(id),
      recording_(std::move(recording)) {}

Storage::~Storage() {
  if (recording_) recording_->retire(id_, alloc_);
  pool_->release(alloc_);
}

}  // namespace kp
