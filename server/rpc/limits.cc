// ServiceLimits validation and the in-flight counter.
#include "server/rpc/limits.h"

#include <cmath>
#include <cstdio>

#include "common/str_format.h"

namespace armplan::rpc {
namespace {

Status CheckCount(const char* name, long value, long max) {
  if (value < 1 || value > max) {
    return InvalidArgumentError(std::string(name) + ": expected 1.." + std::to_string(max) +
                                ", got " + std::to_string(value));
  }
  return OkStatus();
}

}  // namespace

Status ServiceLimits::Validate() const {
  // gRPC sizes are int; 1 GB is far above any request this service reads.
  RETURN_IF_ERROR(CheckCount("max_request_bytes", max_request_bytes, 1L << 30));
  RETURN_IF_ERROR(CheckCount("max_scene_objects", max_scene_objects, 100000));
  RETURN_IF_ERROR(CheckCount("max_scan_rays", max_scan_rays, 10000000));
  RETURN_IF_ERROR(CheckCount("max_concurrent_plans", max_concurrent_plans, 1000));
  RETURN_IF_ERROR(CheckCount("max_streams", max_streams, 10000));
  if (!(max_planning_time_s > 0 && max_planning_time_s <= 3600)) {
    return InvalidArgumentError(
        StrFormat("max_planning_time_s: expected (0, 3600] s, got %g", max_planning_time_s));
  }
  return OkStatus();
}

ConcurrencyLimit::Slot& ConcurrencyLimit::Slot::operator=(Slot&& other) noexcept {
  if (this != &other) {
    Release();
    owner_ = other.owner_;
    other.owner_ = nullptr;
  }
  return *this;
}

void ConcurrencyLimit::Slot::Release() {
  if (owner_) owner_->in_use_.fetch_sub(1, std::memory_order_acq_rel);
  owner_ = nullptr;
}

StatusOr<ConcurrencyLimit::Slot> ConcurrencyLimit::Acquire() {
  // Take a place first and give it back when over: no lock, and never more than max_ granted.
  if (in_use_.fetch_add(1, std::memory_order_acq_rel) >= max_) {
    in_use_.fetch_sub(1, std::memory_order_acq_rel);
    return Status(StatusCode::kResourceExhausted,
                  "expected at most " + std::to_string(max_) + " " + what_ +
                      " at once, got another while they run; retry later");
  }
  return Slot(this);
}

}  // namespace armplan::rpc
