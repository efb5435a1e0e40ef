// The page's buttons: POST /api/home, /api/stop, /api/grab and /api/place call Home, Stop, Grab
// and Place on the server's own API with the page's token; a grab's events stream back as JSON
// lines.
#include <google/protobuf/util/json_util.h>

#include <nlohmann/json.hpp>

#include "server/page/internal/page_server_impl.h"

namespace armplan::page {
namespace {

// Deadlines of the page's calls [s]: Home plans and moves (the API's client uses 120 s), a
// grab runs until it ends, and Stop and Place answer at once.
constexpr double kHomeDeadlineS = 120;
constexpr double kGrabDeadlineS = 600;
constexpr double kStopDeadlineS = 5;

std::string ToJson(const google::protobuf::Message& m) {
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;  // the names of the proto and docs/API.md
  options.always_print_primitive_fields = true;
  std::string out;
  if (!google::protobuf::util::MessageToJsonString(m, &out, options).ok()) return "{}";
  return out;
}

// One grab stream: the call, its reader and whether it has been finished.
struct GrabCall {
  std::shared_ptr<grpc::ClientContext> ctx;
  std::unique_ptr<grpc::ClientReader<v1::GrabEvent>> reader;
  v1::GrabEvent first;
  bool finished = false;

  grpc::Status Finish() {
    finished = true;
    return reader->Finish();
  }
  ~GrabCall() {
    if (finished) return;
    ctx->TryCancel();  // the page went away: cancelling the stream stops the arm (GRAB.md)
    v1::GrabEvent drain;
    while (reader->Read(&drain)) {
    }
    reader->Finish();
  }
};

}  // namespace

void PageServer::Impl::RegisterActions() {
  http.Post("/api/home", [this](const httplib::Request& req, httplib::Response& res) {
    std::shared_ptr<grpc::ClientContext> ctx = NewCall(req, kHomeDeadlineS);
    v1::HomeResponse response;
    const grpc::Status s = stub->Home(ctx.get(), {}, &response);
    if (!s.ok()) return SetGrpcError(s, &res);
    res.set_content(ToJson(response), "application/json");
  });

  // Stop needs no token (the API lets anyone stop the arm); the page's is sent when it has one.
  http.Post("/api/stop", [this](const httplib::Request& req, httplib::Response& res) {
    std::shared_ptr<grpc::ClientContext> ctx = NewCall(req, kStopDeadlineS);
    v1::StopResponse response;
    const grpc::Status s = stub->Stop(ctx.get(), {}, &response);
    if (!s.ok()) return SetGrpcError(s, &res);
    res.set_content(ToJson(response), "application/json");
  });

  // The body is a PlaceRequest in proto3 JSON: {"place": {"x_m": ..., "y_m": ..., "z_m": ...}}.
  http.Post("/api/place", [this](const httplib::Request& req, httplib::Response& res) {
    v1::PlaceRequest request;
    if (const auto parsed = google::protobuf::util::JsonStringToMessage(req.body, &request);
        !parsed.ok()) {
      return SetGrpcError(grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                                       "body: expected a PlaceRequest as JSON, got " +
                                           std::string(parsed.message())),
                          &res);
    }
    std::shared_ptr<grpc::ClientContext> ctx = NewCall(req, kStopDeadlineS);
    v1::PlaceResponse response;
    const grpc::Status s = stub->Place(ctx.get(), request, &response);
    if (!s.ok()) return SetGrpcError(s, &res);
    res.set_content(ToJson(response), "application/json");
  });

  // The body is a GrabRequest in proto3 JSON ({"nearest": true}, {"point": {...}}); empty means
  // the nearest target. Refusals answer with the API's status before anything moves; from the
  // first event on, the answer is a stream of GrabEvent JSON lines ending with the final one.
  http.Post("/api/grab", [this](const httplib::Request& req, httplib::Response& res) {
    v1::GrabRequest request;
    const std::string body = req.body.empty() ? R"({"nearest": true})" : req.body;
    if (const auto parsed = google::protobuf::util::JsonStringToMessage(body, &request);
        !parsed.ok()) {
      return SetGrpcError(grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                                       "body: expected a GrabRequest as JSON, got " +
                                           std::string(parsed.message())),
                          &res);
    }
    auto call = std::make_shared<GrabCall>();
    call->ctx = NewCall(req, kGrabDeadlineS);
    call->reader = stub->Grab(call->ctx.get(), request);
    if (!call->reader->Read(&call->first)) return SetGrpcError(call->Finish(), &res);
    res.set_header("Cache-Control", "no-store");
    res.set_chunked_content_provider("application/x-ndjson",
                                     [call](std::size_t, httplib::DataSink& sink) {
                                       std::string line = ToJson(call->first) + "\n";
                                       bool open = sink.write(line.data(), line.size());
                                       v1::GrabEvent event;
                                       while (open && call->reader->Read(&event)) {
                                         line = ToJson(event) + "\n";
                                         open = sink.write(line.data(), line.size());
                                       }
                                       if (!open) return false;  // ~GrabCall cancels the stream
                                       const grpc::Status s = call->Finish();
                                       if (!s.ok()) {
                                         httplib::Response error;
                                         SetGrpcError(s, &error);
                                         line = error.body + "\n";
                                         sink.write(line.data(), line.size());
                                       }
                                       sink.done();
                                       return true;
                                     });
  });
}

}  // namespace armplan::page
