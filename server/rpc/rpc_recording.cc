// The RPC recording interceptor: one per call, alive only while a recording runs.
#include "server/rpc/rpc_recording.h"

#include <google/protobuf/message.h>
#include <google/protobuf/util/json_util.h>

#include <atomic>
#include <chrono>

#include "common/status.h"
#include "common/str_format.h"
#include "server/rpc/auth.h"

namespace armplan::rpc {
namespace {

constexpr std::string_view kServicePrefix = "/armplan.v1.ArmPlanner/";

uint64_t WallNs() {
  return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                   std::chrono::system_clock::now().time_since_epoch())
                                   .count());
}

std::string TimeJson(uint64_t ns) {
  return StrFormat(R"({"sec":%llu,"nsec":%llu})", static_cast<unsigned long long>(ns / 1000000000),
                   static_cast<unsigned long long>(ns % 1000000000));
}

// gRPC hands interceptors the handler's own message object as void*; every armplan message is a
// protobuf Message (single inheritance, the base at offset 0), which is what gRPC's own
// interceptor tests rely on too.
const google::protobuf::Message* AsMessage(const void* p) {
  return static_cast<const google::protobuf::Message*>(p);
}

// A copy of the message for the writer thread (null past the size limit); bytes: its size.
using MessageCopy = std::shared_ptr<const google::protobuf::Message>;
MessageCopy CopyOf(const google::protobuf::Message* m, std::size_t* bytes) {
  if (!m) return nullptr;
  const std::size_t size = m->ByteSizeLong();
  if (bytes) *bytes = size;
  if (size > kMaxRecordedMessageBytes) return nullptr;
  std::shared_ptr<google::protobuf::Message> copy(m->New());
  copy->CopyFrom(*m);
  return copy;
}

// The message as protobuf JSON (the API's field names, every field), or "null".
std::string MessageJson(const MessageCopy& m) {
  if (!m) return "null";
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  options.always_print_primitive_fields = true;
  std::string out;
  if (!google::protobuf::util::MessageToJsonString(*m, &out, options).ok()) return "null";
  return out;
}

std::atomic<uint64_t> next_call_id{1};

// On the call's thread only copies are made; the JSON is built on the recorder's thread.
class RpcRecordingInterceptor final : public grpc::experimental::Interceptor {
 public:
  RpcRecordingInterceptor(grpc::experimental::ServerRpcInfo* info,
                          std::shared_ptr<record::FlightRecorder> recorder)
      : info_(info),
        recorder_(std::move(recorder)),
        method_(std::string(info->method()).substr(kServicePrefix.size())),
        unary_(info->type() == grpc::experimental::ServerRpcInfo::Type::UNARY),
        // WatchState's states are the hub's /joint_states and /tf already.
        record_stream_(info->type() == grpc::experimental::ServerRpcInfo::Type::SERVER_STREAMING &&
                       method_ != "WatchState"),
        call_id_(next_call_id.fetch_add(1, std::memory_order_relaxed)),
        start_ns_(WallNs()),
        start_(std::chrono::steady_clock::now()) {}

  ~RpcRecordingInterceptor() override {
    // A call gRPC ended without a status of ours (the client went away first).
    if (!finished_) Finish(grpc::Status(grpc::StatusCode::CANCELLED, "the call ended unfinished"));
  }

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    using grpc::experimental::InterceptionHookPoints;
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::POST_RECV_MESSAGE)) {
      request_ = CopyOf(AsMessage(methods->GetRecvMessage()), &request_bytes_);
    }
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_MESSAGE)) {
      if (unary_ || record_stream_)
        response_ = CopyOf(AsMessage(methods->GetSendMessage()), nullptr);
      if (record_stream_ && response_) {
        recorder_->RecordRpcLater(record::kRpcStreamTopic, [message = response_, id = call_id_,
                                                            method = method_, index = responses_,
                                                            ns = WallNs()] {
          return StrFormat(
              R"({"timestamp":%s,"call_id":%llu,"method":%s,"index":%llu,"message":%s})",
              TimeJson(ns).c_str(), static_cast<unsigned long long>(id), JsonQuote(method).c_str(),
              static_cast<unsigned long long>(index), MessageJson(message).c_str());
        });
      }
      ++responses_;
    }
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_STATUS)) {
      Finish(methods->GetSendStatus());
    }
    methods->Proceed();
  }

 private:
  void Finish(grpc::Status status) {
    finished_ = true;
    // The token check may replace the handler's status after us: its verdict is what the
    // client got, and a refused call's request is not kept.
    if (Status auth = CallAuthorized(info_->server_context()); !auth.ok()) {
      status = grpc::Status(grpc::StatusCode::UNAUTHENTICATED, auth.message());
      request_ = nullptr;
      response_ = nullptr;
    }
    const double duration_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    recorder_->RecordRpcLater(
        record::kRpcTopic,
        [request = request_, response = response_, status, duration_s, id = call_id_,
         method = method_, bytes = request_bytes_, responses = responses_, ns = start_ns_] {
          const auto code = static_cast<StatusCode>(status.error_code());
          return StrFormat(
              R"({"timestamp":%s,"call_id":%llu,"method":%s,"request":%s,"request_bytes":%zu,)"
              R"("responses":%llu,"response":%s,"status_code":%d,"status":%s,)"
              R"("status_message":%s,"duration_s":%.6f})",
              TimeJson(ns).c_str(), static_cast<unsigned long long>(id), JsonQuote(method).c_str(),
              MessageJson(request).c_str(), bytes, static_cast<unsigned long long>(responses),
              MessageJson(response).c_str(), static_cast<int>(code),
              JsonQuote(StatusCodeName(code)).c_str(), JsonQuote(status.error_message()).c_str(),
              duration_s);
        });
  }

  grpc::experimental::ServerRpcInfo* info_;
  std::shared_ptr<record::FlightRecorder> recorder_;
  const std::string method_;
  const bool unary_;
  const bool record_stream_;
  const uint64_t call_id_;
  const uint64_t start_ns_;
  const std::chrono::steady_clock::time_point start_;
  MessageCopy request_, response_;
  std::size_t request_bytes_ = 0;
  uint64_t responses_ = 0;
  bool finished_ = false;
};

class RpcRecordingFactory final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit RpcRecordingFactory(std::shared_ptr<record::FlightRecorder> recorder)
      : recorder_(std::move(recorder)) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override {
    if (!recorder_->recording()) return nullptr;  // gRPC then skips this factory for the call
    const std::string_view method = info->method() ? info->method() : "";
    if (method.substr(0, kServicePrefix.size()) != kServicePrefix) return nullptr;  // health...
    return new RpcRecordingInterceptor(info, recorder_);
  }

 private:
  std::shared_ptr<record::FlightRecorder> recorder_;
};

}  // namespace

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface> MakeRpcRecordingInterceptor(
    std::shared_ptr<record::FlightRecorder> recorder) {
  return std::make_unique<RpcRecordingFactory>(std::move(recorder));
}

std::string JsonQuote(std::string_view s) {
  std::string out = "\"";
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += ch;
    } else if (c == '\n') {
      out += "\\n";
    } else if (c < 0x20) {
      out += StrFormat("\\u%04x", c);
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

}  // namespace armplan::rpc
