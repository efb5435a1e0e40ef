// The telemetry hub: channels, fan-out, bounded per-subscriber queues.
#include "server/view/hub.h"

#include <algorithm>
#include <chrono>
#include <utility>

#include "common/str_format.h"

namespace armplan::view {

std::uint64_t NowNs() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::system_clock::now().time_since_epoch())
                                        .count());
}

// ---------------------------------------------------------------------------------------------
// Subscription

Subscription::Subscription(Hub* hub, SubscriberOptions options)
    : hub_(hub), options_(std::move(options)) {}

Subscription::~Subscription() { Close(); }

bool Subscription::WantsLocked(ChannelId channel) const {
  if (options_.all_channels) return true;
  return channel < wanted_.size() && wanted_[channel];
}

bool Subscription::Offer(const Message& m) {
  std::function<void()> notify;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closed_ || !WantsLocked(m.channel)) return false;
    const std::size_t bytes = m.payload ? m.payload->size() : 0;
    queue_.push_back(m);
    queued_bytes_ += bytes;
    std::uint64_t dropped = 0;
    // Drop the oldest, but never the message just queued: one over-large message still goes.
    while (queue_.size() > 1 && (queue_.size() > options_.max_queued_messages ||
                                 queued_bytes_ > options_.max_queued_bytes)) {
      queued_bytes_ -= queue_.front().payload ? queue_.front().payload->size() : 0;
      queue_.pop_front();
      ++dropped;
    }
    dropped_ += dropped;
    if (dropped > 0 && hub_) hub_->CountDropped(dropped);
    notify = notify_;
  }
  cv_.notify_one();
  if (notify) notify();
  return true;
}

void Subscription::OfferChannel(const ChannelInfo& info) {
  std::function<void()> notify;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closed_ || !channels_taken_) return;  // the first TakeNewChannels lists it anyway
    new_channels_.push_back(info);
    notify = notify_;
  }
  cv_.notify_one();
  if (notify) notify();
}

bool Subscription::Pop(Message* out, double timeout_s) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (queue_.empty() && !closed_) {
    cv_.wait_for(lock, std::chrono::duration<double>(std::max(0.0, timeout_s)),
                 [&] { return !queue_.empty() || closed_ || !new_channels_.empty(); });
  }
  if (queue_.empty()) return false;
  *out = std::move(queue_.front());
  queue_.pop_front();
  queued_bytes_ -= out->payload ? out->payload->size() : 0;
  ++delivered_;
  return true;
}

bool Subscription::TryPop(Message* out) { return Pop(out, 0); }

std::vector<ChannelInfo> Subscription::TakeNewChannels() {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!channels_taken_) {
    channels_taken_ = true;
    Hub* hub = hub_;
    lock.unlock();
    // Channels added between here and the lock below arrive through OfferChannel too; drop
    // those already listed.
    std::vector<ChannelInfo> all = hub ? hub->Channels() : std::vector<ChannelInfo>{};
    lock.lock();
    const ChannelId listed = all.empty() ? 0 : all.back().id;
    for (const ChannelInfo& c : new_channels_) {
      if (c.id > listed) all.push_back(c);
    }
    new_channels_.clear();
    return all;
  }
  std::vector<ChannelInfo> fresh;
  fresh.swap(new_channels_);
  return fresh;
}

Status Subscription::Want(ChannelId channel, bool want) {
  Hub* hub;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    hub = hub_;
  }
  Hub::Channel* c = hub ? hub->Find(channel) : nullptr;
  if (!c) {
    return NotFoundError(StrFormat("channel: expected one of the hub's channels, got id %u",
                                   static_cast<unsigned>(channel)));
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closed_ || options_.all_channels) return OkStatus();
    if (wanted_.size() <= channel) wanted_.resize(channel + 1, false);
    if (wanted_[channel] == want) return OkStatus();
    wanted_[channel] = want;
  }
  hub->CountWant(channel, want ? 1 : -1);
  if (want && c->info.spec.latched) {
    Message last;
    {
      std::lock_guard<std::mutex> lock(c->latched_mutex);
      last = c->latched;
    }
    if (last.payload) Offer(last);
  }
  return OkStatus();
}

void Subscription::SetNotify(std::function<void()> notify) {
  std::lock_guard<std::mutex> lock(mutex_);
  notify_ = std::move(notify);
}

void Subscription::Close() {
  Hub* hub;
  std::vector<bool> wanted;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closed_) return;
    closed_ = true;
    hub = hub_;
    hub_ = nullptr;
    wanted.swap(wanted_);
    notify_ = nullptr;
  }
  cv_.notify_all();
  if (!hub) return;
  hub->Forget(this);
  if (options_.all_channels) {
    hub->all_channel_subscribers_.fetch_sub(1);
  } else {
    for (ChannelId id = 0; id < wanted.size(); ++id) {
      if (wanted[id]) hub->CountWant(id, -1);
    }
  }
}

bool Subscription::closed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return closed_;
}

SubscriberStats Subscription::Stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return {.name = options_.name,
          .delivered = delivered_,
          .dropped = dropped_,
          .queued = queue_.size(),
          .queued_bytes = queued_bytes_};
}

// ---------------------------------------------------------------------------------------------
// Hub

Hub::~Hub() {
  std::unique_lock<std::shared_mutex> lock(mutex_);
  for (Subscription* sub : subscribers_) {
    {
      std::lock_guard<std::mutex> sub_lock(sub->mutex_);
      sub->hub_ = nullptr;
      sub->closed_ = true;
    }
    sub->cv_.notify_all();
  }
  subscribers_.clear();
}

StatusOr<ChannelId> Hub::AddChannel(ChannelSpec spec) {
  if (spec.topic.empty()) return InvalidArgumentError("topic: expected a name, got ''");
  if (spec.schema_name.empty()) {
    return InvalidArgumentError(
        StrFormat("%s: schema_name: expected a name, got ''", spec.topic.c_str()));
  }
  ChannelInfo info;
  std::vector<Subscription*> subscribers;
  {
    std::unique_lock<std::shared_mutex> lock(mutex_);
    const std::size_t n = channel_count_.load(std::memory_order_relaxed);
    for (std::size_t i = 0; i < n; ++i) {
      if (channels_[i].info.spec.topic == spec.topic) {
        return Status(StatusCode::kAlreadyExists,
                      StrFormat("topic: expected a new one, got %s again", spec.topic.c_str()));
      }
    }
    if (n == kMaxChannels) {
      return Status(StatusCode::kResourceExhausted,
                    StrFormat("channels: expected at most %zu, got one more (%s)", kMaxChannels,
                              spec.topic.c_str()));
    }
    Channel& c = channels_[n];
    c.info.id = static_cast<ChannelId>(n + 1);
    c.info.spec = std::move(spec);
    info = c.info;
    channel_count_.store(n + 1, std::memory_order_release);
    // Told under the lock, so that a subscriber added meanwhile lists it exactly once.
    for (Subscription* sub : subscribers_) sub->OfferChannel(info);
  }
  return info.id;
}

std::vector<ChannelInfo> Hub::Channels() const {
  const std::size_t n = channel_count_.load(std::memory_order_acquire);
  std::vector<ChannelInfo> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) out.push_back(channels_[i].info);
  return out;
}

ChannelId Hub::FindChannel(std::string_view topic) const {
  const std::size_t n = channel_count_.load(std::memory_order_acquire);
  for (std::size_t i = 0; i < n; ++i) {
    if (channels_[i].info.spec.topic == topic) return channels_[i].info.id;
  }
  return 0;
}

Hub::Channel* Hub::Find(ChannelId channel) const {
  if (channel == 0 || channel > channel_count_.load(std::memory_order_acquire)) return nullptr;
  return &channels_[channel - 1];
}

bool Hub::Wanted(ChannelId channel) const {
  const Channel* c = Find(channel);
  if (!c) return false;
  return c->info.spec.latched || all_channel_subscribers_.load(std::memory_order_relaxed) > 0 ||
         c->wanted_by.load(std::memory_order_relaxed) > 0;
}

void Hub::Publish(ChannelId channel, std::uint64_t timestamp_ns, std::string payload) {
  Channel* c = Find(channel);
  if (!c || !Wanted(channel)) return;
  Message m{.channel = channel,
            .timestamp_ns = timestamp_ns,
            .payload = std::make_shared<const std::string>(std::move(payload))};
  if (c->info.spec.latched) {
    std::lock_guard<std::mutex> lock(c->latched_mutex);
    c->latched = m;
  }
  std::shared_lock<std::shared_mutex> lock(mutex_);
  for (Subscription* sub : subscribers_) sub->Offer(m);
}

std::shared_ptr<Subscription> Hub::Subscribe(SubscriberOptions options) {
  std::shared_ptr<Subscription> sub(new Subscription(this, std::move(options)));
  std::vector<Message> latched;
  {
    std::unique_lock<std::shared_mutex> lock(mutex_);
    subscribers_.push_back(sub.get());
    if (sub->options_.all_channels) {
      all_channel_subscribers_.fetch_add(1);
      const std::size_t n = channel_count_.load(std::memory_order_relaxed);
      for (std::size_t i = 0; i < n; ++i) {
        if (!channels_[i].info.spec.latched) continue;
        std::lock_guard<std::mutex> latched_lock(channels_[i].latched_mutex);
        if (channels_[i].latched.payload) latched.push_back(channels_[i].latched);
      }
    }
  }
  for (const Message& m : latched) sub->Offer(m);
  return sub;
}

std::vector<SubscriberStats> Hub::Stats() const {
  std::shared_lock<std::shared_mutex> lock(mutex_);
  std::vector<SubscriberStats> out;
  out.reserve(subscribers_.size());
  for (const Subscription* sub : subscribers_) out.push_back(sub->Stats());
  return out;
}

void Hub::Forget(Subscription* sub) {
  std::unique_lock<std::shared_mutex> lock(mutex_);
  subscribers_.erase(std::remove(subscribers_.begin(), subscribers_.end(), sub),
                     subscribers_.end());
}

void Hub::CountWant(ChannelId channel, int delta) {
  if (Channel* c = Find(channel)) c->wanted_by.fetch_add(delta, std::memory_order_relaxed);
}

}  // namespace armplan::view
