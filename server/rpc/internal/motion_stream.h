// The stream of a call that moves the arm (Grab, Grip, MoveToJoints, MoveToPoint,
// ExecuteTrajectory). The token's verdict and the stream cap come before anything moves; the
// motion then runs on a thread of its own and hands its events to the client's stream through a
// queue, so a slow client never holds the arm between two control cycles; a client that goes away
// mid-motion stops the arm rather than leaving it unattended.
//
//   return internal::StreamMotion<v1::GripEvent>(ctx, stream_limit(), Controller(),
//       [req](grab::GrabController& c, internal::EventQueue<v1::GripEvent>& events) -> Status {
//         ... read req, run the motion, events.Push(...) for each event ...
//       });
#pragma once

#include <grpcpp/grpcpp.h>

#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>

#include "common/status.h"
#include "server/grab/grab_controller.h"
#include "server/rpc/auth.h"
#include "server/rpc/internal/reactors.h"
#include "server/rpc/limits.h"
#include "server/rpc/status_mapping.h"

namespace armplan::rpc::internal {

//! The events a motion's thread has produced and its stream has not written yet, in order.
template <typename Event>
class EventQueue {
 public:
  void Push(Event e) {
    std::lock_guard<std::mutex> lock(mutex_);
    events_.push_back(std::move(e));
    cv_.notify_all();
  }
  //! Replaces the newest unwritten event when `stale(it)` (e.g. a progress event the client has
  //! not taken yet), appends otherwise.
  template <typename Stale>
  void PushReplacing(Event e, Stale stale) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!events_.empty() && stale(events_.back())) {
      events_.back() = std::move(e);
    } else {
      events_.push_back(std::move(e));
    }
    cv_.notify_all();
  }
  //! Runs fn(events) on the unwritten events, under the queue's lock.
  template <typename Fn>
  void Edit(Fn fn) {
    std::lock_guard<std::mutex> lock(mutex_);
    fn(events_);
  }

  //! The motion's end: no event follows; `status` is the one the stream finishes with.
  void Finish(Status status) {
    std::lock_guard<std::mutex> lock(mutex_);
    status_ = std::move(status);
    done_ = true;
    cv_.notify_all();
  }
  //! The next event to write, waiting for one; nullopt once the motion has ended and every event
  //! is taken. An event for which `held_until_end` is true waits for the end (which may edit it).
  std::optional<Event> Next(bool (*held_until_end)(const Event&)) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [this] { return done_ || !events_.empty(); });
    if (events_.empty()) return std::nullopt;
    if (held_until_end && held_until_end(events_.front())) {
      cv_.wait(lock, [this] { return done_; });
    }
    Event e = std::move(events_.front());
    events_.pop_front();
    return e;
  }
  Status status() {
    std::lock_guard<std::mutex> lock(mutex_);
    return status_;
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Event> events_;
  bool done_ = false;
  Status status_;
};

//! Reads the request, runs the motion on `controller`, pushes its events; returns the status the
//! stream finishes with (a refusal before any event is the call's status).
template <typename Event>
using MotionWork = std::function<Status(grab::GrabController&, EventQueue<Event>&)>;

//! The stream of a motion call: see the top of this file. `held_until_end` marks an event that
//! waits for the motion's end before it is written (Grab's final event, which the end fills in).
template <typename Event>
grpc::ServerWriteReactor<Event>* StreamMotion(grpc::CallbackServerContext* ctx,
                                              ConcurrencyLimit& streams,
                                              grab::GrabController* controller,
                                              MotionWork<Event> work,
                                              bool (*held_until_end)(const Event&) = nullptr) {
  Status allowed = CallAuthorized(ctx);
  StatusOr<ConcurrencyLimit::Slot> slot = streams.Acquire();
  if (allowed.ok() && !slot.ok()) allowed = slot.status();
  grab::GrabController* c = allowed.ok() ? controller : nullptr;
  auto held = std::make_shared<std::optional<ConcurrencyLimit::Slot>>();
  if (slot.ok()) held->emplace(std::move(*slot));
  auto on_cancel = [c] {
    if (c) (void)c->Stop(grab::StopMode::kHoldPosition);
  };
  return new ThreadedWriter<Event>(
      [c, work = std::move(work), allowed, held,
       held_until_end](ThreadedWriter<Event>* writer) -> grpc::Status {
        if (!allowed.ok()) return ToGrpcStatus(allowed);
        if (!c) return ToGrpcStatus(NoServosStatus());
        EventQueue<Event> events;
        std::thread runner([&] { events.Finish(work(*c, events)); });
        bool client_gone = false;
        while (std::optional<Event> e = events.Next(held_until_end)) {
          // A client gone mid-motion is handled by OnCancel (Stop); keep draining to the end.
          if (!client_gone && !writer->Write(*e)) client_gone = true;
        }
        runner.join();
        return ToGrpcStatus(events.status());
      },
      on_cancel);
}

}  // namespace armplan::rpc::internal
