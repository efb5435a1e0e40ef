// PageServer::Impl, shared by page_server.cc (files, the URDF, start and stop),
// page_actions.cc (the buttons' POST handlers) and page_events.cc (the telemetry stream).
#pragma once

#include <httplib.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include "armplan/v1/arm_planner.grpc.pb.h"
#include "common/status.h"
#include "server/page/page_server.h"

namespace armplan::page {

struct PageServer::Impl {
  PageServerOptions options;
  httplib::Server http;
  std::unique_ptr<v1::ArmPlanner::Stub> stub;
  std::thread thread;
  int port = 0;
  std::atomic<bool> stopping{false};

  // gRPC calls in flight for the page (a grab's stream): Stop cancels them so that the HTTP
  // worker threads can return.
  std::mutex calls_mutex;
  std::set<grpc::ClientContext*> calls;

  //! A context for one call: the page's bearer token (if any) as the call's, registered for Stop.
  std::shared_ptr<grpc::ClientContext> NewCall(const httplib::Request& req, double deadline_s);

  void RegisterActions();  // page_actions.cc
  void RegisterEvents();   // page_events.cc
};

//! The "Authorization" header, or ?token= for EventSource (which cannot set headers), as the
//! value of a gRPC "authorization" metadata entry; "" when the page sent none.
std::string BearerFrom(const httplib::Request& req);

//! A gRPC failure as the page's JSON error {"error": "UNAUTHENTICATED", "message": ...} with an
//! HTTP status that means the same (401, 403, 400, 409, 404, 503, 504, 500).
void SetGrpcError(const grpc::Status& status, httplib::Response* res);

}  // namespace armplan::page
