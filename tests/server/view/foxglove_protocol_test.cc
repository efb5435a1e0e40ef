// Foxglove WebSocket protocol v1 (ws-protocol docs/spec.md): the bytes of a Message Data frame,
// the JSON of serverInfo / advertise / status, the client ops, and the upgrade's token check.
#include "server/view/foxglove_protocol.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace armplan::view::foxglove {
namespace {

using nlohmann::json;

TEST(FoxgloveProtocolTest, MessageDataIsOpcodeIdTimestampPayloadLittleEndian) {
  const std::string frame = MessageData(0x04030201u, 0x0c0b0a0908070605ull, "{\"a\":1}");
  const std::string expected = std::string("\x01", 1) + std::string("\x01\x02\x03\x04", 4) +
                               std::string("\x05\x06\x07\x08\x09\x0a\x0b\x0c", 8) + "{\"a\":1}";
  EXPECT_EQ(frame, expected);
  // The spec's layout: 1 + 4 + 8 header bytes.
  EXPECT_EQ(MessageData(7, 0, "").size(), 13u);
  const std::string zero = MessageData(0, 0, std::string("\0x", 2));
  EXPECT_EQ(zero.substr(13), std::string("\0x", 2));  // payload bytes untouched, NUL included
}

TEST(FoxgloveProtocolTest, ServerInfoHasTheRequiredFields) {
  const json j = json::parse(ServerInfo("armplan-server", "123"));
  EXPECT_EQ(j["op"], "serverInfo");
  EXPECT_EQ(j["name"], "armplan-server");
  EXPECT_TRUE(j["capabilities"].is_array());
  EXPECT_EQ(j["sessionId"], "123");
  EXPECT_TRUE(j["metadata"].is_object());
}

TEST(FoxgloveProtocolTest, AdvertiseListsEveryChannelWithSchema) {
  ChannelInfo a{.id = 1,
                .spec = {.topic = "/tf",
                         .schema_name = "foxglove.FrameTransforms",
                         .schema = "{\"type\":\"object\"}"}};
  ChannelInfo b{.id = 7, .spec = {.topic = "/grab", .schema_name = "foxglove.Log", .schema = "{}"}};
  const json j = json::parse(Advertise({a, b}));
  EXPECT_EQ(j["op"], "advertise");
  ASSERT_EQ(j["channels"].size(), 2u);
  const json& c = j["channels"][0];
  EXPECT_EQ(c["id"], 1);
  EXPECT_EQ(c["topic"], "/tf");
  EXPECT_EQ(c["encoding"], "json");
  EXPECT_EQ(c["schemaName"], "foxglove.FrameTransforms");
  EXPECT_EQ(c["schema"], "{\"type\":\"object\"}");
  EXPECT_EQ(c["schemaEncoding"], "jsonschema");
  EXPECT_EQ(j["channels"][1]["id"], 7);
  EXPECT_EQ(json::parse(Advertise({}))["channels"].size(), 0u);
}

TEST(FoxgloveProtocolTest, StatusCarriesLevelMessageAndOptionalId) {
  json j = json::parse(StatusMessage(1, "slow", "armplan.drops"));
  EXPECT_EQ(j["op"], "status");
  EXPECT_EQ(j["level"], 1);
  EXPECT_EQ(j["message"], "slow");
  EXPECT_EQ(j["id"], "armplan.drops");
  EXPECT_FALSE(json::parse(StatusMessage(2, "bad")).contains("id"));
}

TEST(FoxgloveProtocolTest, ParsesSubscribeAndUnsubscribe) {
  StatusOr<ClientOp> sub = ParseClientText(
      R"({"op":"subscribe","subscriptions":[{"id":0,"channelId":3},{"id":1,"channelId":5}]})");
  ASSERT_TRUE(sub.ok()) << sub.status().ToString();
  EXPECT_EQ(sub->kind, ClientOp::Kind::kSubscribe);
  ASSERT_EQ(sub->subscriptions.size(), 2u);
  EXPECT_EQ(sub->subscriptions[0].id, 0u);
  EXPECT_EQ(sub->subscriptions[0].channel_id, 3u);
  EXPECT_EQ(sub->subscriptions[1].id, 1u);
  EXPECT_EQ(sub->subscriptions[1].channel_id, 5u);

  StatusOr<ClientOp> unsub =
      ParseClientText(R"({"op":"unsubscribe","subscriptionIds":[0, 4294967295]})");
  ASSERT_TRUE(unsub.ok()) << unsub.status().ToString();
  EXPECT_EQ(unsub->kind, ClientOp::Kind::kUnsubscribe);
  EXPECT_EQ(unsub->subscription_ids, (std::vector<std::uint32_t>{0, 4294967295u}));

  StatusOr<ClientOp> other = ParseClientText(R"({"op":"getParameters","parameterNames":[]})");
  ASSERT_TRUE(other.ok());
  EXPECT_EQ(other->kind, ClientOp::Kind::kUnsupported);
  EXPECT_EQ(other->op, "getParameters");
}

TEST(FoxgloveProtocolTest, RejectsMalformedClientText) {
  for (const char* bad : {"not json", "[1,2]", R"({"noop":1})", R"({"op":5})",
                          R"({"op":"subscribe"})", R"({"op":"subscribe","subscriptions":[1]})",
                          R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]})",
                          R"({"op":"subscribe","subscriptions":[{"id":1.5,"channelId":1}]})",
                          R"({"op":"subscribe","subscriptions":[{"id":1}]})",
                          R"({"op":"subscribe","subscriptions":[{"id":4294967296,"channelId":1}]})",
                          R"({"op":"unsubscribe","subscriptionIds":["a"]})"}) {
    StatusOr<ClientOp> op = ParseClientText(bad);
    EXPECT_FALSE(op.ok()) << bad;
    if (!op.ok()) {
      EXPECT_EQ(op.status().code(), StatusCode::kInvalidArgument) << bad;
      EXPECT_NE(op.status().message().find("expected"), std::string::npos) << bad;
    }
  }
}

TEST(FoxgloveProtocolTest, QueryParameterDecodes) {
  EXPECT_EQ(QueryParameter("/?token=abc", "token"), "abc");
  EXPECT_EQ(QueryParameter("/x?a=1&token=a%2Bb%3d&c=2", "token"), "a+b=");
  EXPECT_EQ(QueryParameter("/?token=a+b", "token"), "a b");
  EXPECT_EQ(QueryParameter("/?tokens=abc", "token"), "");
  EXPECT_EQ(QueryParameter("/", "token"), "");
  EXPECT_EQ(QueryParameter("/?token", "token"), "");
}

TEST(FoxgloveProtocolTest, TokenFromHeaderOrQuery) {
  const std::string token = "0123456789abcdef-token";
  EXPECT_TRUE(UpgradeCarriesToken("/", "", ""));  // no token set: open
  EXPECT_TRUE(UpgradeCarriesToken("/", "Bearer " + token, token));
  EXPECT_TRUE(UpgradeCarriesToken("/?token=" + token, "", token));
  EXPECT_FALSE(UpgradeCarriesToken("/", "", token));
  EXPECT_FALSE(UpgradeCarriesToken("/", "Bearer wrong", token));
  EXPECT_FALSE(UpgradeCarriesToken("/", token, token));  // no "Bearer "
  EXPECT_FALSE(UpgradeCarriesToken("/?token=" + token + "x", "", token));
}

}  // namespace
}  // namespace armplan::view::foxglove
