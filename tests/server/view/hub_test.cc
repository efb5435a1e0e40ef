// The telemetry hub: fan-out, channel filters, latched channels, bounded queues that drop the
// oldest, and a publisher that never waits on a stalled consumer.
#include "server/view/hub.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <future>
#include <string>
#include <thread>
#include <vector>

#include "common/str_format.h"
#include "server/view/channels.h"

namespace armplan::view {
namespace {

ChannelId Add(Hub& hub, const std::string& topic, bool latched = false) {
  StatusOr<ChannelId> id = hub.AddChannel(
      {.topic = topic, .schema_name = "test.Text", .schema = "{}", .latched = latched});
  EXPECT_TRUE(id.ok()) << id.status().ToString();
  return id.ok() ? *id : 0;
}

std::vector<std::string> Drain(Subscription& sub) {
  std::vector<std::string> out;
  Message m;
  while (sub.TryPop(&m)) out.push_back(*m.payload);
  return out;
}

TEST(HubTest, FansOutToEverySubscriberInOrder) {
  Hub hub;
  const ChannelId a = Add(hub, "/a");
  auto s1 = hub.Subscribe({.name = "one"});
  auto s2 = hub.Subscribe({.name = "two"});
  for (int i = 0; i < 5; ++i) hub.Publish(a, 100 + i, std::to_string(i));
  const std::vector<std::string> expected = {"0", "1", "2", "3", "4"};
  EXPECT_EQ(Drain(*s1), expected);
  EXPECT_EQ(Drain(*s2), expected);
  EXPECT_EQ(s1->Stats().delivered, 5u);
  EXPECT_EQ(s1->Stats().dropped, 0u);
}

TEST(HubTest, MessagesCarryChannelAndTimestampAndShareOnePayload) {
  Hub hub;
  Add(hub, "/a");
  const ChannelId b = Add(hub, "/b");
  auto s1 = hub.Subscribe({.name = "one"});
  auto s2 = hub.Subscribe({.name = "two"});
  hub.Publish(b, 123456789, "payload");
  Message m1, m2;
  ASSERT_TRUE(s1->TryPop(&m1));
  ASSERT_TRUE(s2->TryPop(&m2));
  EXPECT_EQ(m1.channel, b);
  EXPECT_EQ(m1.timestamp_ns, 123456789u);
  EXPECT_EQ(m1.payload.get(), m2.payload.get());  // one copy for all
}

TEST(HubTest, RejectsDuplicateAndEmptyTopics) {
  Hub hub;
  Add(hub, "/a");
  EXPECT_EQ(hub.AddChannel({.topic = "/a", .schema_name = "x", .schema = "{}"}).status().code(),
            StatusCode::kAlreadyExists);
  EXPECT_EQ(hub.AddChannel({.topic = "", .schema_name = "x", .schema = "{}"}).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(hub.AddChannel({.topic = "/c", .schema_name = "", .schema = "{}"}).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(hub.FindChannel("/a"), 1u);
  EXPECT_EQ(hub.FindChannel("/nope"), 0u);
}

TEST(HubTest, FilteredSubscriberGetsOnlyWhatItWants) {
  Hub hub;
  const ChannelId a = Add(hub, "/a"), b = Add(hub, "/b");
  auto sub = hub.Subscribe({.name = "client", .all_channels = false});
  EXPECT_FALSE(hub.Wanted(a));
  hub.Publish(a, 1, "a-before");
  ASSERT_TRUE(sub->Want(b, true).ok());
  EXPECT_TRUE(hub.Wanted(b));
  EXPECT_FALSE(hub.Wanted(a));
  hub.Publish(a, 2, "a-unwanted");
  hub.Publish(b, 3, "b-wanted");
  EXPECT_EQ(Drain(*sub), std::vector<std::string>{"b-wanted"});
  ASSERT_TRUE(sub->Want(b, false).ok());
  EXPECT_FALSE(hub.Wanted(b));
  hub.Publish(b, 4, "b-after");
  EXPECT_TRUE(Drain(*sub).empty());
  EXPECT_EQ(sub->Want(99, true).code(), StatusCode::kNotFound);
}

TEST(HubTest, NothingIsWantedWithoutSubscribersAndClosingForgets) {
  Hub hub;
  const ChannelId a = Add(hub, "/a");
  EXPECT_FALSE(hub.Wanted(a));
  auto sub = hub.Subscribe({.name = "all"});
  EXPECT_TRUE(hub.Wanted(a));
  sub->Close();
  EXPECT_FALSE(hub.Wanted(a));
  EXPECT_TRUE(hub.Stats().empty());
  auto filtered = hub.Subscribe({.name = "f", .all_channels = false});
  ASSERT_TRUE(filtered->Want(a, true).ok());
  filtered.reset();  // destruction closes
  EXPECT_FALSE(hub.Wanted(a));
}

TEST(HubTest, LatchedChannelReachesLateSubscribers) {
  Hub hub;
  const ChannelId urdf = Add(hub, "/robot_description", /*latched=*/true);
  EXPECT_TRUE(hub.Wanted(urdf));  // always built: someone may come later
  hub.Publish(urdf, 1, "<robot v1/>");
  hub.Publish(urdf, 2, "<robot v2/>");
  auto all = hub.Subscribe({.name = "late recorder"});
  EXPECT_EQ(Drain(*all), std::vector<std::string>{"<robot v2/>"});
  auto client = hub.Subscribe({.name = "late client", .all_channels = false});
  EXPECT_TRUE(Drain(*client).empty());
  ASSERT_TRUE(client->Want(urdf, true).ok());
  EXPECT_EQ(Drain(*client), std::vector<std::string>{"<robot v2/>"});
}

TEST(HubTest, FullQueueDropsTheOldestAndCounts) {
  Hub hub;
  const ChannelId a = Add(hub, "/a");
  auto slow = hub.Subscribe({.name = "slow", .max_queued_messages = 3});
  auto fast = hub.Subscribe({.name = "fast"});
  for (int i = 0; i < 10; ++i) hub.Publish(a, i, std::to_string(i));
  EXPECT_EQ(slow->Stats().dropped, 7u);
  EXPECT_EQ(slow->Stats().queued, 3u);
  EXPECT_EQ(Drain(*slow), (std::vector<std::string>{"7", "8", "9"}));
  EXPECT_EQ(fast->Stats().dropped, 0u);
  EXPECT_EQ(Drain(*fast).size(), 10u);
  EXPECT_EQ(hub.total_dropped(), 7u);
}

TEST(HubTest, ByteBoundDropsButKeepsOneOversizedMessage) {
  Hub hub;
  const ChannelId a = Add(hub, "/a");
  auto sub = hub.Subscribe({.name = "bytes", .max_queued_bytes = 10});
  hub.Publish(a, 1, "12345");
  hub.Publish(a, 2, "67890");
  EXPECT_EQ(sub->Stats().queued_bytes, 10u);
  hub.Publish(a, 3, std::string(25, 'x'));  // alone over the bound: still delivered
  EXPECT_EQ(sub->Stats().dropped, 2u);
  EXPECT_EQ(Drain(*sub), std::vector<std::string>{std::string(25, 'x')});
  EXPECT_EQ(sub->Stats().queued_bytes, 0u);
}

TEST(HubTest, StalledConsumerNeverBlocksThePublisher) {
  Hub hub;
  const ChannelId a = Add(hub, "/a");
  auto stalled = hub.Subscribe({.name = "stalled", .max_queued_messages = 16});
  // The consumer never pops: the publisher must go on regardless, dropping the oldest.
  constexpr int kMessages = 20000;
  auto done = std::async(std::launch::async, [&] {
    for (int i = 0; i < kMessages; ++i) hub.Publish(a, i, "x");
    return true;
  });
  // A publisher that waited on the consumer would never finish: wait generously, not for speed.
  ASSERT_EQ(done.wait_for(std::chrono::seconds(60)), std::future_status::ready);
  EXPECT_EQ(stalled->Stats().dropped, static_cast<std::uint64_t>(kMessages - 16));
  EXPECT_EQ(stalled->Stats().queued, 16u);
}

TEST(HubTest, PopWaitsForAMessageFromAnotherThread) {
  Hub hub;
  const ChannelId a = Add(hub, "/a");
  auto sub = hub.Subscribe({.name = "waiter"});
  std::thread producer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    hub.Publish(a, 42, "late");
  });
  Message m;
  EXPECT_TRUE(sub->Pop(&m, 30.0));
  EXPECT_EQ(*m.payload, "late");
  producer.join();
  EXPECT_FALSE(sub->Pop(&m, 0.01));  // nothing more: times out
}

TEST(HubTest, CloseWakesAWaitingPop) {
  Hub hub;
  Add(hub, "/a");
  auto sub = hub.Subscribe({.name = "closing"});
  std::thread closer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    sub->Close();
  });
  Message m;
  EXPECT_FALSE(sub->Pop(&m, 60.0));
  closer.join();
  EXPECT_TRUE(sub->closed());
}

TEST(HubTest, NewChannelsAreListedOnceEach) {
  Hub hub;
  Add(hub, "/a");
  auto sub = hub.Subscribe({.name = "advertiser", .all_channels = false});
  Add(hub, "/b");
  std::vector<ChannelInfo> first = sub->TakeNewChannels();
  ASSERT_EQ(first.size(), 2u);
  EXPECT_EQ(first[0].spec.topic, "/a");
  EXPECT_EQ(first[1].spec.topic, "/b");
  EXPECT_TRUE(sub->TakeNewChannels().empty());
  std::atomic<int> notified{0};
  sub->SetNotify([&] { ++notified; });
  Add(hub, "/c");
  EXPECT_EQ(notified.load(), 1);
  std::vector<ChannelInfo> next = sub->TakeNewChannels();
  ASSERT_EQ(next.size(), 1u);
  EXPECT_EQ(next[0].spec.topic, "/c");
  EXPECT_EQ(next[0].id, 3u);
}

TEST(HubTest, ManyPublishersAndSubscribersAtOnce) {
  Hub hub;
  const ChannelId a = Add(hub, "/a"), b = Add(hub, "/b");
  constexpr int kPerPublisher = 5000;
  std::vector<std::shared_ptr<Subscription>> subs;
  subs.reserve(4);
  for (int i = 0; i < 4; ++i) subs.push_back(hub.Subscribe({.name = StrFormat("s%d", i)}));
  std::atomic<bool> stop{false};
  std::vector<std::thread> consumers;
  std::vector<std::uint64_t> popped(subs.size(), 0);
  for (std::size_t i = 0; i < subs.size(); ++i) {
    consumers.emplace_back([&, i] {
      Message m;
      while (!stop.load() || subs[i]->Stats().queued > 0) {
        if (subs[i]->Pop(&m, 0.01)) ++popped[i];
      }
    });
  }
  std::thread p1([&] {
    for (int i = 0; i < kPerPublisher; ++i) hub.Publish(a, i, "a");
  });
  std::thread p2([&] {
    for (int i = 0; i < kPerPublisher; ++i) hub.Publish(b, i, "b");
  });
  // A subscriber joining and leaving during the run.
  std::thread churn([&] {
    for (int i = 0; i < 100; ++i) hub.Subscribe({.name = "churn", .all_channels = false})->Close();
  });
  p1.join();
  p2.join();
  churn.join();
  stop = true;
  for (auto& t : consumers) t.join();
  for (std::size_t i = 0; i < subs.size(); ++i) {
    const SubscriberStats s = subs[i]->Stats();
    EXPECT_EQ(s.delivered + s.dropped, 2u * kPerPublisher) << s.name;
    EXPECT_EQ(popped[i], s.delivered);
  }
}

TEST(ArmChannelsTest, AddsTheStandardTopicsWithTheirSchemas) {
  Hub hub;
  StatusOr<ArmChannels> ch = AddArmChannels(hub, /*sim=*/false);
  ASSERT_TRUE(ch.ok()) << ch.status().ToString();
  EXPECT_EQ(ch->truth, 0u);
  EXPECT_EQ(hub.FindChannel(kTfTopic), ch->tf);
  std::vector<ChannelInfo> all = hub.Channels();
  for (const ChannelInfo& c : all) {
    EXPECT_EQ(c.spec.message_encoding, "json") << c.spec.topic;
    EXPECT_EQ(c.spec.schema_encoding, "jsonschema") << c.spec.topic;
    EXPECT_NE(c.spec.schema.find(c.spec.schema_name), std::string::npos) << c.spec.topic;
  }
  EXPECT_EQ(AddArmChannels(hub, false).status().code(), StatusCode::kAlreadyExists);
  EXPECT_EQ(hub.FindChannel(kRobotDescriptionTopic), 0u);  // only with a URDF to publish
  ASSERT_TRUE(AddRobotDescriptionChannel(hub, &*ch).ok());
  EXPECT_EQ(hub.FindChannel(kRobotDescriptionTopic), ch->robot_description);
  EXPECT_TRUE(hub.Wanted(ch->robot_description));  // latched
  Hub sim_hub;
  StatusOr<ArmChannels> sim = AddArmChannels(sim_hub, /*sim=*/true);
  ASSERT_TRUE(sim.ok());
  EXPECT_NE(sim->truth, 0u);
  EXPECT_EQ(sim_hub.Channels().size(), all.size() + 1);
}

}  // namespace
}  // namespace armplan::view
