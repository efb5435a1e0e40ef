// The Foxglove server over a real socket, with a hand-written WebSocket client (RFC 6455) so
// that the test controls the reading: the upgrade's subprotocol and token checks, and a client
// that stops reading while the hub publishes far more than it can hold.
#include "server/view/foxglove_server.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "server/view/foxglove_protocol.h"
#include "tests/server/view/raw_ws_client.h"

namespace armplan::view {
namespace {

using wstest::RawClient;

using nlohmann::json;

std::uint64_t Le(const std::string& s, std::size_t at, int bytes) {
  std::uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) {
    v = (v << 8) | static_cast<unsigned char>(s[at + static_cast<std::size_t>(i)]);
  }
  return v;
}

struct Fixture {
  std::shared_ptr<Hub> hub = std::make_shared<Hub>();
  ChannelId big = 0;
  std::unique_ptr<FoxgloveServer> server;

  explicit Fixture(FoxgloveServerOptions options) {
    StatusOr<ChannelId> id =
        hub->AddChannel({.topic = "/big", .schema_name = "test.Blob", .schema = "{}"});
    EXPECT_TRUE(id.ok());
    big = *id;
    options.listen_address = "127.0.0.1:0";
    StatusOr<std::unique_ptr<FoxgloveServer>> s = FoxgloveServer::Start(hub, options);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    if (s.ok()) server = std::move(*s);
  }
};

TEST(FoxgloveServerTest, RefusesUpgradeWithoutSubprotocolOrToken) {
  const std::string token = "0123456789abcdef0123";
  Fixture f({.auth_token = token});
  ASSERT_TRUE(f.server);
  {
    RawClient c(f.server->port());
    ASSERT_TRUE(c.connected());
    EXPECT_NE(c.Upgrade("/?token=" + token, "", /*with_subprotocol=*/false).find(" 400 "),
              std::string::npos);
  }
  {
    RawClient c(f.server->port());
    EXPECT_NE(c.Upgrade("/", "").find(" 401 "), std::string::npos);
  }
  {
    RawClient c(f.server->port());
    EXPECT_NE(c.Upgrade("/", "Authorization: Bearer nope-nope-nope-nope\r\n").find(" 401 "),
              std::string::npos);
  }
  {
    RawClient c(f.server->port());
    const std::string head = c.Upgrade("/", "Authorization: Bearer " + token + "\r\n");
    EXPECT_NE(head.find(" 101 "), std::string::npos) << head;
    EXPECT_NE(head.find("foxglove.websocket.v1"), std::string::npos) << head;
  }
  {
    RawClient c(f.server->port());
    EXPECT_NE(c.Upgrade("/?token=" + token, "").find(" 101 "), std::string::npos);
  }
}

TEST(FoxgloveServerTest, RefusesNonLoopbackWithoutTokenOrTls) {
  auto hub = std::make_shared<Hub>();
  StatusOr<std::unique_ptr<FoxgloveServer>> s =
      FoxgloveServer::Start(hub, {.listen_address = "0.0.0.0:0"});
  EXPECT_EQ(s.status().code(), StatusCode::kFailedPrecondition);
  s = FoxgloveServer::Start(hub, {.listen_address = "nonsense"});
  EXPECT_EQ(s.status().code(), StatusCode::kInvalidArgument);
}

TEST(FoxgloveServerTest, ClientThatStopsReadingLosesOldestMessagesNotThePublisher) {
  Fixture f({.max_queued_messages = 8, .max_send_buffer_bytes = std::size_t{64} * 1024});
  ASSERT_TRUE(f.server);
  RawClient c(f.server->port());
  ASSERT_NE(c.Upgrade("/", "").find(" 101 "), std::string::npos);
  int opcode = 0;
  std::string payload;
  ASSERT_TRUE(c.ReadFrame(&opcode, &payload));
  EXPECT_EQ(opcode, 1);
  EXPECT_EQ(json::parse(payload)["op"], "serverInfo");
  ASSERT_TRUE(c.ReadFrame(&opcode, &payload));
  const json adv = json::parse(payload);
  ASSERT_EQ(adv["op"], "advertise");
  ASSERT_EQ(adv["channels"].size(), 1u);
  EXPECT_EQ(adv["channels"][0]["topic"], "/big");
  const std::uint32_t kSubscription = 77;
  c.SendText(
      json{{"op", "subscribe"}, {"subscriptions", {{{"id", kSubscription}, {"channelId", f.big}}}}}
          .dump());
  // Wait (by the hub's count, not the clock) until the subscription is in.
  while (!f.hub->Wanted(f.big)) std::this_thread::sleep_for(std::chrono::milliseconds(1));

  // 2000 x 32 KiB = 64 MiB, far beyond the socket buffers, the 64 KiB send bound and the
  // 8-message queue. The client reads nothing meanwhile; the loop must still finish.
  constexpr int kMessages = 2000;
  for (int i = 0; i < kMessages; ++i) {
    std::string blob = std::to_string(i) + ":";
    blob.resize(std::size_t{32} * 1024, 'x');
    f.hub->Publish(f.big, 1000 + static_cast<std::uint64_t>(i), std::move(blob));
  }
  std::vector<FoxgloveClientStats> stats = f.server->Clients();
  ASSERT_EQ(stats.size(), 1u);
  EXPECT_GT(stats[0].queue.dropped, 0u);
  EXPECT_EQ(stats[0].subscriptions, 1u);

  // Now read: frames are Message Data for our subscription, in order, ending with the last
  // message published (the freshest survive); a drop report may come as a status message.
  int last = -1;
  std::uint64_t received = 0;
  bool saw_drop_status = false;
  while (last != kMessages - 1 && c.ReadFrame(&opcode, &payload)) {
    if (opcode == 1) {
      const json st = json::parse(payload);
      if (st["op"] == "status" && st["id"] == "armplan.drops") saw_drop_status = true;
      continue;
    }
    ASSERT_EQ(opcode, 2);  // binary
    ASSERT_GE(payload.size(), 13u);
    EXPECT_EQ(static_cast<unsigned char>(payload[0]), foxglove::kMessageDataOpcode);
    EXPECT_EQ(Le(payload, 1, 4), kSubscription);
    const int index = std::stoi(payload.substr(13, payload.find(':', 13) - 13));
    EXPECT_EQ(Le(payload, 5, 8), 1000u + static_cast<std::uint64_t>(index));
    EXPECT_GT(index, last);
    last = index;
    ++received;
  }
  EXPECT_EQ(last, kMessages - 1);
  stats = f.server->Clients();
  ASSERT_EQ(stats.size(), 1u);
  // Every message was either sent or dropped, none lost without being counted.
  EXPECT_EQ(received + stats[0].queue.dropped, static_cast<std::uint64_t>(kMessages));
  EXPECT_EQ(f.server->total_dropped(), stats[0].queue.dropped);
  EXPECT_TRUE(saw_drop_status);
}

TEST(FoxgloveServerTest, UnsubscribeStopsTheStreamAndBadOpsGetAStatus) {
  Fixture f({});
  ASSERT_TRUE(f.server);
  RawClient c(f.server->port());
  ASSERT_NE(c.Upgrade("/", "").find(" 101 "), std::string::npos);
  int opcode = 0;
  std::string payload;
  ASSERT_TRUE(c.ReadFrame(&opcode, &payload));  // serverInfo
  ASSERT_TRUE(c.ReadFrame(&opcode, &payload));  // advertise
  c.SendText(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":999}]})");
  ASSERT_TRUE(c.ReadFrame(&opcode, &payload));
  json st = json::parse(payload);
  EXPECT_EQ(st["op"], "status");
  EXPECT_EQ(st["level"], 2);
  c.SendText("{oops");
  ASSERT_TRUE(c.ReadFrame(&opcode, &payload));
  EXPECT_EQ(json::parse(payload)["op"], "status");

  c.SendText(
      json{{"op", "subscribe"}, {"subscriptions", {{{"id", 5}, {"channelId", f.big}}}}}.dump());
  while (!f.hub->Wanted(f.big)) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  f.hub->Publish(f.big, 1, "one");
  ASSERT_TRUE(c.ReadFrame(&opcode, &payload));
  EXPECT_EQ(opcode, 2);
  EXPECT_EQ(payload.substr(13), "one");
  c.SendText(R"({"op":"unsubscribe","subscriptionIds":[5]})");
  while (f.hub->Wanted(f.big)) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  f.hub->Publish(f.big, 2, "two");  // nobody wants it: not sent
  // A new channel is advertised to the connected client (and "two" never arrives).
  ASSERT_TRUE(
      f.hub->AddChannel({.topic = "/late", .schema_name = "test.Late", .schema = "{}"}).ok());
  ASSERT_TRUE(c.ReadFrame(&opcode, &payload));
  const json adv = json::parse(payload);
  EXPECT_EQ(adv["op"], "advertise");
  EXPECT_EQ(adv["channels"][0]["topic"], "/late");
}

}  // namespace
}  // namespace armplan::view
