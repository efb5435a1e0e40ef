// Bearer-token interceptor and the verdict registry handlers consult.
#include "server/rpc/auth.h"

#include <fstream>
#include <mutex>
#include <sstream>
#include <unordered_map>

namespace armplan::rpc {
namespace {

constexpr std::string_view kServicePrefix = "/armplan.v1.ArmPlanner/";
constexpr std::string_view kBearer = "Bearer ";
constexpr std::size_t kMinTokenChars = 16;
constexpr std::size_t kMaxTokenChars = 4096;

// Refused calls in flight, by server context: the interceptor that refused a call outlives its
// handler (gRPC destroys interceptors when the call ends), so it erases its own entry.
class Refusals {
 public:
  void Add(const grpc::ServerContextBase* ctx, std::string message) {
    std::lock_guard<std::mutex> lock(mutex_);
    refused_[ctx] = std::move(message);
  }
  void Remove(const grpc::ServerContextBase* ctx) {
    std::lock_guard<std::mutex> lock(mutex_);
    refused_.erase(ctx);
  }
  bool Find(const grpc::ServerContextBase* ctx, std::string* message) const {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = refused_.find(ctx);
    if (it == refused_.end()) return false;
    *message = it->second;
    return true;
  }

 private:
  mutable std::mutex mutex_;
  std::unordered_map<const grpc::ServerContextBase*, std::string> refused_;
};

Refusals& TheRefusals() {
  static Refusals* refusals = new Refusals();  // never destroyed: calls may end at exit
  return *refusals;
}

class TokenInterceptor final : public grpc::experimental::Interceptor {
 public:
  TokenInterceptor(grpc::experimental::ServerRpcInfo* info, const std::string& token)
      : info_(info), token_(token) {}
  ~TokenInterceptor() override {
    if (refused_) TheRefusals().Remove(info_->server_context());
  }

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    using grpc::experimental::InterceptionHookPoints;
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::POST_RECV_INITIAL_METADATA)) {
      Decide(*methods->GetRecvInitialMetadata());
    }
    if (refused_ &&
        methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_STATUS)) {
      // Whatever the handler answered, the client learns only that it was refused.
      methods->ModifySendStatus(grpc::Status(grpc::StatusCode::UNAUTHENTICATED, message_));
    }
    methods->Proceed();
  }

 private:
  void Decide(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) {
    const std::string method = info_->method() ? info_->method() : "";
    if (!MethodNeedsToken(method)) return;
    const auto it = metadata.find("authorization");
    if (it == metadata.end()) {
      Refuse(method + ": expected metadata 'authorization: Bearer <token>', got none");
      return;
    }
    const std::string_view value(it->second.data(), it->second.size());
    if (value.substr(0, kBearer.size()) != kBearer) {
      // The value is not echoed: it may be a token sent the wrong way.
      Refuse(method + ": expected an authorization value 'Bearer <token>', got another scheme");
      return;
    }
    if (!ConstantTimeEquals(value.substr(kBearer.size()), token_)) {
      Refuse(method + ": expected the server's bearer token, got a different one");
    }
  }
  void Refuse(std::string message) {
    refused_ = true;
    message_ = message;
    TheRefusals().Add(info_->server_context(), std::move(message));
  }

  grpc::experimental::ServerRpcInfo* info_;
  const std::string& token_;  // owned by the factory, which outlives the server's calls
  bool refused_ = false;
  std::string message_;
};

class TokenInterceptorFactory final
    : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit TokenInterceptorFactory(std::string token) : token_(std::move(token)) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override {
    return new TokenInterceptor(info, token_);
  }

 private:
  const std::string token_;
};

}  // namespace

bool MethodNeedsToken(std::string_view full_method) {
  if (full_method.substr(0, kServicePrefix.size()) != kServicePrefix) return false;
  return full_method.substr(kServicePrefix.size()) != "Stop";
}

bool ConstantTimeEquals(std::string_view a, std::string_view b) {
  // Walk the longer string whole and fold every difference in, so the time says nothing about
  // the position of the first wrong character.
  const std::size_t n = std::max(a.size(), b.size());
  unsigned diff = a.size() == b.size() ? 0u : 1u;
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff |= static_cast<unsigned>(x ^ y);
  }
  return diff == 0;
}

Status ValidateToken(std::string_view token, std::string_view source) {
  // Never put the token itself in a message: messages reach logs.
  if (token.size() < kMinTokenChars || token.size() > kMaxTokenChars) {
    return InvalidArgumentError(std::string(source) + ": expected a token of " +
                                std::to_string(kMinTokenChars) + ".." +
                                std::to_string(kMaxTokenChars) + " characters, got " +
                                std::to_string(token.size()));
  }
  for (std::size_t i = 0; i < token.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(token[i]);
    if (c < 0x21 || c > 0x7e) {
      return InvalidArgumentError(std::string(source) +
                                  ": expected printable ASCII without spaces, got byte " +
                                  std::to_string(c) + " at offset " + std::to_string(i));
    }
  }
  return OkStatus();
}

StatusOr<std::string> ReadTokenFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFoundError("token file " + path + ": expected a readable file, got none");
  std::ostringstream text;
  text << in.rdbuf();
  std::string token = text.str();
  while (!token.empty() && (token.back() == '\n' || token.back() == '\r' ||
                            token.back() == ' ' || token.back() == '\t')) {
    token.pop_back();
  }
  if (Status s = ValidateToken(token, "token file " + path); !s.ok()) return s;
  return token;
}

std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>>
MakeTokenInterceptors(std::string token) {
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> out;
  out.push_back(std::make_unique<TokenInterceptorFactory>(std::move(token)));
  return out;
}

Status CallAuthorized(const grpc::ServerContextBase* ctx) {
  std::string message;
  if (TheRefusals().Find(ctx, &message)) return Status(StatusCode::kUnauthenticated, message);
  return OkStatus();
}

}  // namespace armplan::rpc
