// The server's resource limits and a counter that caps calls in flight.
//
//   ConcurrencyLimit streams("WatchState streams", limits.max_streams);
//   StatusOr<ConcurrencyLimit::Slot> slot = streams.Acquire();   // RESOURCE_EXHAUSTED when full
//   if (!slot.ok()) return Finish(ToGrpcStatus(slot.status()));  // the slot frees on destruction
#pragma once

#include <atomic>
#include <string>

#include "common/status.h"

namespace armplan::rpc {

//! What one server accepts; each bound is enforced with a status that names the limit and the
//! value (docs/API.md, "Limits").
struct ServiceLimits {
  int max_request_bytes = 16 << 20;  //!< Largest request message [bytes]; gRPC: RESOURCE_EXHAUSTED.
  int max_scene_objects = 256;       //!< Cylinders, and boxes, per scene; INVALID_ARGUMENT.
  int max_scan_rays = 100000;        //!< Rays in a request's scan; INVALID_ARGUMENT.
  double max_planning_time_s = 60;   //!< Largest PlanMotion time_budget_s [s]; INVALID_ARGUMENT.
  int max_concurrent_plans = 2;      //!< PlanMotion calls in flight; RESOURCE_EXHAUSTED beyond.
  int max_streams = 8;               //!< Server-streaming calls open at once; RESOURCE_EXHAUSTED.

  //! OK when every bound is positive and within what the server can represent.
  Status Validate() const;
};

//! Counts calls of one kind in flight and refuses one beyond `max`. Thread-safe, lock-free.
class ConcurrencyLimit {
 public:
  //! what: the plural noun for messages, e.g. "PlanMotion calls".
  ConcurrencyLimit(std::string what, int max) : what_(std::move(what)), max_(max) {}
  ConcurrencyLimit(const ConcurrencyLimit&) = delete;
  ConcurrencyLimit& operator=(const ConcurrencyLimit&) = delete;

  //! Holds one place until destroyed (movable, not copyable).
  class Slot {
   public:
    Slot(Slot&& other) noexcept : owner_(other.owner_) { other.owner_ = nullptr; }
    Slot& operator=(Slot&& other) noexcept;
    Slot(const Slot&) = delete;
    Slot& operator=(const Slot&) = delete;
    ~Slot() { Release(); }
    //! Gives the place back early (idempotent).
    void Release();

   private:
    friend class ConcurrencyLimit;
    explicit Slot(ConcurrencyLimit* owner) : owner_(owner) {}
    ConcurrencyLimit* owner_;
  };

  //! A place, or RESOURCE_EXHAUSTED "expected at most N <what> at once, got another ...".
  StatusOr<Slot> Acquire();
  int in_use() const { return in_use_.load(std::memory_order_relaxed); }
  int max() const { return max_; }

 private:
  const std::string what_;
  const int max_;
  std::atomic<int> in_use_{0};
};

}  // namespace armplan::rpc
