// The telemetry hub: named channels (topic, schema, encoding) and a publish call that fans each
// message out to every subscriber (the Foxglove server, the MCAP recorder, the page) through a
// bounded queue of its own, so that a slow subscriber never blocks a publisher (the control loop).
//
//   Hub hub;
//   StatusOr<ChannelId> tf = hub.AddChannel({.topic = "/tf", .schema_name =
//   "foxglove.FrameTransforms",
//                                            .schema = kFrameTransformsSchema});
//   std::shared_ptr<Subscription> sub = hub.Subscribe({.name = "mcap recorder"});
//   if (hub.Wanted(*tf)) hub.Publish(*tf, NowNs(), json_text);      // producer, any thread
//   Message m;  while (sub->Pop(&m, 0.1)) Write(m);                  // consumer, its own thread
//
// A queue that is full drops its oldest message (the view wants the freshest) and counts it; the
// publisher never waits on a consumer. A payload is shared by all subscribers (one copy).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <shared_mutex>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"

namespace armplan::view {

using ChannelId = std::uint32_t;

//! What a channel carries. Foxglove's well-known schemas travel as JSON Schema text, the
//! messages as JSON (server/view/schemas.h).
struct ChannelSpec {
  std::string topic{};        //!< "/tf"; unique in a hub.
  std::string schema_name{};  //!< "foxglove.FrameTransforms".
  std::string schema{};       //!< The schema text (JSON Schema for "jsonschema").
  std::string schema_encoding = "jsonschema";
  std::string message_encoding = "json";
  //! The last message is kept and handed to every subscriber that starts wanting the channel
  //! later (the URDF on /robot_description; the current plan).
  bool latched = false;
};

struct ChannelInfo {
  ChannelId id = 0;  //!< 1, 2, ... in the order added; never reused.
  ChannelSpec spec{};
};

//! One published message. payload is shared between the subscribers that got it.
struct Message {
  ChannelId channel = 0;
  std::uint64_t timestamp_ns = 0;  //!< Wall clock, ns since the Unix epoch (NowNs()).
  std::shared_ptr<const std::string> payload{};
};

struct SubscriberOptions {
  std::string name{};  //!< In drop reports: "foxglove 127.0.0.1:53122", "mcap out.mcap".
  //! All channels, now and later (a recorder); false: none until Want() (a Foxglove client).
  bool all_channels = true;
  //! Queue bounds: past either, the oldest message is dropped. 1024 messages is 20 s of the
  //! 50 Hz joint feedback; 16 MiB is ~400 full LIDAR scans as JSON.
  std::size_t max_queued_messages = 1024;
  std::size_t max_queued_bytes = std::size_t{16} << 20;
};

//! Counters of one subscriber (Hub::Stats, and the drop reports).
struct SubscriberStats {
  std::string name{};
  std::uint64_t delivered = 0;  //!< Popped by the consumer.
  std::uint64_t dropped = 0;    //!< Thrown out of a full queue.
  std::size_t queued = 0;       //!< Waiting now.
  std::size_t queued_bytes = 0;
};

class Hub;

//! A subscriber's end: its queue, its channel filter and its counters. Thread-safe; Pop is
//! meant for one consumer thread.
class Subscription {
 public:
  ~Subscription();
  Subscription(const Subscription&) = delete;
  Subscription& operator=(const Subscription&) = delete;

  //! The next message, waiting up to timeout_s [s]; false on timeout or once closed and empty.
  bool Pop(Message* out, double timeout_s);
  //! The next message if one is queued, without waiting.
  bool TryPop(Message* out);
  //! Channels added since the last call (the first call: all so far), for advertising. A new
  //! channel also wakes Pop (which then returns false if no message came).
  std::vector<ChannelInfo> TakeNewChannels();
  //! Starts (or stops) taking a channel; a latched channel's last message is queued at once.
  //! NOT_FOUND for an unknown channel.
  Status Want(ChannelId channel, bool want);
  //! Called (on the publisher's thread, without this subscription's lock; keep it short) after a
  //! message or a new channel is queued: lets an event-loop consumer post a wake-up instead of a
  //! thread.
  void SetNotify(std::function<void()> notify);
  //! Stops delivery: the hub forgets this subscriber, Pop returns what is queued, then false.
  void Close();
  bool closed() const;
  SubscriberStats Stats() const;
  const std::string& name() const { return options_.name; }

 private:
  friend class Hub;
  Subscription(Hub* hub, SubscriberOptions options);
  // Publisher side: queue (dropping the oldest past the bounds) if wanted. Returns whether it
  // was queued.
  bool Offer(const Message& m);
  void OfferChannel(const ChannelInfo& info);
  bool WantsLocked(ChannelId channel) const;

  Hub* hub_;  // null once closed or the hub is gone
  const SubscriberOptions options_;
  mutable std::mutex mutex_;  // guards everything below
  std::condition_variable cv_;
  std::deque<Message> queue_;
  std::size_t queued_bytes_ = 0;
  std::vector<bool> wanted_;  // by channel id; all_channels ignores it
  std::vector<ChannelInfo> new_channels_;
  bool channels_taken_ = false;
  std::function<void()> notify_;
  bool closed_ = false;
  std::uint64_t delivered_ = 0, dropped_ = 0;
};

//! Channels and their subscribers. Publish, Wanted and AddChannel are safe from any thread.
class Hub {
 public:
  Hub() = default;
  ~Hub();  // closes every subscription still open
  Hub(const Hub&) = delete;
  Hub& operator=(const Hub&) = delete;

  static constexpr std::size_t kMaxChannels = 256;
  //! ALREADY_EXISTS for a topic already added, INVALID_ARGUMENT for an empty topic or schema
  //! name, RESOURCE_EXHAUSTED past kMaxChannels. Subscribers learn of it through TakeNewChannels.
  StatusOr<ChannelId> AddChannel(ChannelSpec spec);
  std::vector<ChannelInfo> Channels() const;
  //! 0 when no channel has this topic.
  ChannelId FindChannel(std::string_view topic) const;

  //! Someone takes this channel (or it is latched): else a producer may skip building the
  //! message. One atomic load.
  bool Wanted(ChannelId channel) const;
  //! Hands the message to every subscriber that wants the channel; never waits on a consumer.
  //! Unknown channels are ignored (a producer's bug is not the control loop's failure).
  void Publish(ChannelId channel, std::uint64_t timestamp_ns, std::string payload);

  std::shared_ptr<Subscription> Subscribe(SubscriberOptions options);
  //! Every open subscriber's counters.
  std::vector<SubscriberStats> Stats() const;
  //! Messages dropped so far by all subscribers, closed ones included.
  std::uint64_t total_dropped() const { return total_dropped_.load(std::memory_order_relaxed); }

 private:
  friend class Subscription;
  struct Channel {
    ChannelInfo info;
    std::atomic<int> wanted_by{0};  // subscribers taking it
    std::mutex latched_mutex;
    Message latched;  // latched channels: the last message
  };
  void Forget(Subscription* sub);  // Subscription::Close
  void CountWant(ChannelId channel, int delta);
  void CountDropped(std::uint64_t n) { total_dropped_.fetch_add(n, std::memory_order_relaxed); }
  Channel* Find(ChannelId channel) const;  // null when unknown

  // Channels live in a fixed array and are never removed, so Wanted and Publish find one with
  // an atomic load and no lock.
  std::unique_ptr<Channel[]> channels_{new Channel[kMaxChannels]};  // index id - 1
  std::atomic<std::size_t> channel_count_{0};
  mutable std::shared_mutex mutex_;  // guards subscribers_ and adding channels
  std::vector<Subscription*> subscribers_;
  std::atomic<int> all_channel_subscribers_{0};
  std::atomic<std::uint64_t> total_dropped_{0};
};

//! The wall clock in ns since the Unix epoch: the timestamps Foxglove and MCAP expect.
std::uint64_t NowNs();

}  // namespace armplan::view
