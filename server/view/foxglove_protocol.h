// The Foxglove WebSocket protocol, subprotocol "foxglove.websocket.v1" (github.com/foxglove/
// ws-protocol, docs/spec.md): the messages armplan's server sends and the client operations it
// understands, without any transport. Text messages are JSON objects with an "op"; binary ones
// start with a one-byte opcode, integers little-endian.
//
//   std::string frame = MessageData(/*subscription_id=*/3, NowNs(), payload);  // send as binary
//   StatusOr<ClientOp> op = ParseClientText(R"({"op":"subscribe","subscriptions":[...]})");
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/status.h"
#include "server/view/hub.h"

namespace armplan::view::foxglove {

inline constexpr const char* kSubprotocol = "foxglove.websocket.v1";
inline constexpr std::uint8_t kMessageDataOpcode = 0x01;  //!< Server -> client binary.

//! serverInfo: name, no optional capabilities (the server only streams), sessionId; metadata
//! says what armplan adds (the drop counters' meaning).
std::string ServerInfo(const std::string& name, const std::string& session_id);
//! advertise: every channel with id, topic, encoding, schemaName, schema, schemaEncoding.
std::string Advertise(const std::vector<ChannelInfo>& channels);
//! status: level 0 info, 1 warning, 2 error; id "" for none.
std::string StatusMessage(int level, const std::string& message, const std::string& id = "");
//! Message Data: 0x01, uint32 subscription id, uint64 timestamp [ns], payload.
std::string MessageData(std::uint32_t subscription_id, std::uint64_t timestamp_ns,
                        std::string_view payload);

struct SubscriptionRequest {
  std::uint32_t id = 0;          //!< The client's subscription id.
  std::uint32_t channel_id = 0;  //!< An advertised channel.
};

//! A client's text message.
struct ClientOp {
  enum class Kind { kSubscribe, kUnsubscribe, kUnsupported } kind = Kind::kUnsupported;
  std::string op;                                  //!< As sent, for kUnsupported's answer.
  std::vector<SubscriptionRequest> subscriptions;  //!< kSubscribe.
  std::vector<std::uint32_t> subscription_ids;     //!< kUnsubscribe.
};

//! INVALID_ARGUMENT for text that is not a JSON object with a string "op", or a subscribe /
//! unsubscribe whose fields are not what the spec says (ids: integers in [0, 2^32)).
StatusOr<ClientOp> ParseClientText(std::string_view text);

//! "host:port" or "[v6]:port" -> host, port; INVALID_ARGUMENT otherwise.
StatusOr<std::pair<std::string, std::uint16_t>> SplitHostPort(const std::string& address);

//! The value of a query parameter of a request target ("/?token=a%2Bb" -> "a+b": percent- and
//! plus-decoded); "" when absent.
std::string QueryParameter(std::string_view resource, std::string_view key);
//! The upgrade request carries the token: "Authorization: Bearer <token>", or ?token=<token>.
//! Compared in time that depends only on the lengths.
bool UpgradeCarriesToken(std::string_view resource, std::string_view authorization,
                         std::string_view token);

}  // namespace armplan::view::foxglove
