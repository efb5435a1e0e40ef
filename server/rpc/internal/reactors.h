// How the service's handlers answer: unary calls through Answer (the token's verdict first),
// server streams through ThreadedWriter (a thread of its own that blocks on each write).
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <condition_variable>
#include <functional>
#include <limits>
#include <mutex>
#include <thread>
#include <utility>

#include "common/status.h"
#include "server/rpc/auth.h"
#include "server/rpc/status_mapping.h"

namespace armplan::rpc::internal {

//! What is left of the client's deadline [s] (infinity without one).
inline double SecondsLeft(grpc::CallbackServerContext* ctx) {
  const auto deadline = ctx->deadline();
  if (deadline == std::chrono::system_clock::time_point::max()) {
    return std::numeric_limits<double>::infinity();
  }
  return std::chrono::duration<double>(deadline - std::chrono::system_clock::now()).count();
}

//! Finishes a unary call with fn()'s status; a call the token interceptor refused does no work
//! (server/rpc/auth.h).
template <typename Fn>
grpc::ServerUnaryReactor* Answer(grpc::CallbackServerContext* ctx, Fn&& fn) {
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  Status allowed = CallAuthorized(ctx);
  reactor->Finish(ToGrpcStatus(allowed.ok() ? fn() : allowed));
  return reactor;
}

// A server stream written from a thread of its own: body() calls Write, which blocks until gRPC
// has taken the message (or returns false once the client is gone), and returns the status the
// stream finishes with. Deletes itself when gRPC is done with it.
template <typename T>
class ThreadedWriter final : public grpc::ServerWriteReactor<T> {
 public:
  using Body = std::function<grpc::Status(ThreadedWriter*)>;
  ThreadedWriter(Body body, std::function<void()> on_cancel) : on_cancel_(std::move(on_cancel)) {
    std::thread([this, body = std::move(body)] {
      const grpc::Status status = body(this);
      this->Finish(status);  // the last touch: OnDone may delete this at once
    }).detach();
  }

  bool Write(const T& message) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (cancelled_ || failed_) return false;
    message_ = message;
    pending_ = true;
    lock.unlock();
    this->StartWrite(&message_);  // outside the lock: OnWriteDone may run inline
    lock.lock();
    cv_.wait(lock, [this] { return !pending_; });
    return !failed_ && !cancelled_;
  }
  bool cancelled() {
    std::lock_guard<std::mutex> lock(mutex_);
    return cancelled_;
  }
  //! Sleeps until `t` or until the client cancels, whichever comes first; false once cancelled
  //! (a stream at a low rate gives its thread and its stream slot back at the cancel, not at
  //! the end of its period).
  bool SleepUntil(std::chrono::steady_clock::time_point t) {
    std::unique_lock<std::mutex> lock(mutex_);
    return !cv_.wait_until(lock, t, [this] { return cancelled_; });
  }

  void OnWriteDone(bool ok) override {
    std::lock_guard<std::mutex> lock(mutex_);
    pending_ = false;
    if (!ok) failed_ = true;
    cv_.notify_all();
  }
  void OnCancel() override {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      cancelled_ = true;
      cv_.notify_all();
    }
    if (on_cancel_) on_cancel_();
  }
  void OnDone() override { delete this; }

 private:
  std::function<void()> on_cancel_;
  std::mutex mutex_;
  std::condition_variable cv_;
  T message_;
  bool pending_ = false, failed_ = false, cancelled_ = false;
};

}  // namespace armplan::rpc::internal
