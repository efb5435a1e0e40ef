// Foxglove WebSocket protocol v1: message encoding and client-op parsing.
#include "server/view/foxglove_protocol.h"

#include <cstdlib>
#include <limits>
#include <nlohmann/json.hpp>

#include "common/str_format.h"
#include "server/rpc/auth.h"

namespace armplan::view::foxglove {
namespace {

using nlohmann::json;

void PutLe(std::string* out, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

// An id field: an integer in [0, 2^32).
StatusOr<std::uint32_t> ReadId(const json& j, const char* key, const std::string& where) {
  const auto it = j.find(key);
  if (it == j.end() || !it->is_number_integer() ||
      (it->is_number_unsigned()
           ? it->get<std::uint64_t>() > 0xffffffffu
           : it->get<std::int64_t>() < 0 || it->get<std::int64_t>() > 0xffffffffLL)) {
    return InvalidArgumentError(StrFormat("%s.%s: expected an integer in [0, 2^32), got %s",
                                          where.c_str(), key,
                                          it == j.end() ? "none" : it->dump().c_str()));
  }
  return static_cast<std::uint32_t>(it->get<std::uint64_t>());
}

}  // namespace

std::string ServerInfo(const std::string& name, const std::string& session_id) {
  return json{{"op", "serverInfo"},
              {"name", name},
              {"capabilities", json::array()},
              {"metadata",
               {{"drops",
                 "a client that reads slower than the server publishes loses the oldest "
                 "messages of its queue; a status message says how many"}}},
              {"sessionId", session_id}}
      .dump();
}

std::string Advertise(const std::vector<ChannelInfo>& channels) {
  json list = json::array();
  for (const ChannelInfo& c : channels) {
    list.push_back({{"id", c.id},
                    {"topic", c.spec.topic},
                    {"encoding", c.spec.message_encoding},
                    {"schemaName", c.spec.schema_name},
                    {"schema", c.spec.schema},
                    {"schemaEncoding", c.spec.schema_encoding}});
  }
  return json{{"op", "advertise"}, {"channels", std::move(list)}}.dump();
}

std::string StatusMessage(int level, const std::string& message, const std::string& id) {
  json j = {{"op", "status"}, {"level", level}, {"message", message}};
  if (!id.empty()) j["id"] = id;
  return j.dump();
}

std::string MessageData(std::uint32_t subscription_id, std::uint64_t timestamp_ns,
                        std::string_view payload) {
  std::string frame;
  frame.reserve(1 + 4 + 8 + payload.size());
  frame.push_back(static_cast<char>(kMessageDataOpcode));
  PutLe(&frame, subscription_id, 4);
  PutLe(&frame, timestamp_ns, 8);
  frame.append(payload);
  return frame;
}

StatusOr<ClientOp> ParseClientText(std::string_view text) {
  const json j = json::parse(text, /*cb=*/nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    return InvalidArgumentError("message: expected a JSON object, got " +
                                std::string(text.substr(0, 80)));
  }
  const auto op = j.find("op");
  if (op == j.end() || !op->is_string()) {
    return InvalidArgumentError("op: expected a string, got " +
                                (op == j.end() ? std::string("none") : op->dump()));
  }
  ClientOp out;
  out.op = op->get<std::string>();
  if (out.op == "subscribe") {
    out.kind = ClientOp::Kind::kSubscribe;
    const auto subs = j.find("subscriptions");
    if (subs == j.end() || !subs->is_array()) {
      return InvalidArgumentError("subscribe.subscriptions: expected an array");
    }
    for (std::size_t i = 0; i < subs->size(); ++i) {
      const json& s = (*subs)[i];
      const std::string where = StrFormat("subscriptions[%zu]", i);
      if (!s.is_object()) return InvalidArgumentError(where + ": expected an object");
      ASSIGN_OR_RETURN(const std::uint32_t id, ReadId(s, "id", where));
      ASSIGN_OR_RETURN(const std::uint32_t channel, ReadId(s, "channelId", where));
      out.subscriptions.push_back({.id = id, .channel_id = channel});
    }
  } else if (out.op == "unsubscribe") {
    out.kind = ClientOp::Kind::kUnsubscribe;
    const auto ids = j.find("subscriptionIds");
    if (ids == j.end() || !ids->is_array()) {
      return InvalidArgumentError("unsubscribe.subscriptionIds: expected an array");
    }
    for (std::size_t i = 0; i < ids->size(); ++i) {
      const json wrapped = {{"id", (*ids)[i]}};
      ASSIGN_OR_RETURN(const std::uint32_t id,
                       ReadId(wrapped, "id", StrFormat("subscriptionIds[%zu]", i)));
      out.subscription_ids.push_back(id);
    }
  }
  return out;
}

std::string QueryParameter(std::string_view resource, std::string_view key) {
  const std::size_t q = resource.find('?');
  if (q == std::string_view::npos) return "";
  std::string_view query = resource.substr(q + 1);
  while (!query.empty()) {
    const std::size_t amp = query.find('&');
    const std::string_view pair = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
    const std::size_t eq = pair.find('=');
    if (pair.substr(0, eq) != key) continue;
    if (eq == std::string_view::npos) return "";
    std::string value;
    const std::string_view raw = pair.substr(eq + 1);
    for (std::size_t i = 0; i < raw.size(); ++i) {
      auto hex = [](char c) -> int {
        if (c >= '0' && c <= '9') return c - '0';
        if (c >= 'a' && c <= 'f') return c - 'a' + 10;
        if (c >= 'A' && c <= 'F') return c - 'A' + 10;
        return -1;
      };
      if (raw[i] == '%' && i + 2 < raw.size() && hex(raw[i + 1]) >= 0 && hex(raw[i + 2]) >= 0) {
        value.push_back(static_cast<char>(hex(raw[i + 1]) * 16 + hex(raw[i + 2])));
        i += 2;
      } else {
        value.push_back(raw[i] == '+' ? ' ' : raw[i]);
      }
    }
    return value;
  }
  return "";
}

bool UpgradeCarriesToken(std::string_view resource, std::string_view authorization,
                         std::string_view token) {
  if (token.empty()) return true;
  constexpr std::string_view kBearer = "Bearer ";
  const bool header = authorization.substr(0, kBearer.size()) == kBearer &&
                      rpc::ConstantTimeEquals(authorization.substr(kBearer.size()), token);
  const bool query = rpc::ConstantTimeEquals(QueryParameter(resource, "token"), token);
  return header || query;
}

StatusOr<std::pair<std::string, std::uint16_t>> SplitHostPort(const std::string& address) {
  const std::size_t colon = address.rfind(':');
  std::string host = colon == std::string::npos ? "" : address.substr(0, colon);
  const std::string port_text = colon == std::string::npos ? "" : address.substr(colon + 1);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  char* end = nullptr;
  const long port = port_text.empty() ? -1 : std::strtol(port_text.c_str(), &end, 10);
  if (host.empty() || port < 0 || port > 65535 || *end != '\0') {
    return InvalidArgumentError("--foxglove: expected HOST:PORT (port 0..65535), got '" + address +
                                "'");
  }
  return std::make_pair(host, static_cast<std::uint16_t>(port));
}

}  // namespace armplan::view::foxglove
