// The flight recorder's view of the gRPC calls: a server interceptor that writes each
// armplan.v1.ArmPlanner call (request as protobuf JSON, status, duration, last response) to /rpc
// and each message of a server stream other than WatchState (every GrabEvent) to /rpc/stream.
//
//   std::vector<std::unique_ptr<ServerInterceptorFactoryInterface>> f = MakeTokenInterceptors(t);
//   f.push_back(MakeRpcRecordingInterceptor(recorder));
//   builder.experimental().SetInterceptorCreators(std::move(f));
//
// While nothing is recorded the factory creates no interceptor: calls pay one atomic load.
// Calls that started before a recording started are not in it.
#pragma once

#include <grpcpp/support/server_interceptor.h>

#include <memory>
#include <string>
#include <string_view>

#include "server/record/flight_recorder.h"

namespace armplan::rpc {

//! Requests and responses larger than this (serialised) are recorded by size only [bytes]: a
//! 100,000-target ComputeIkPacked would otherwise be megabytes of JSON per call.
inline constexpr std::size_t kMaxRecordedMessageBytes = std::size_t{64} * 1024;

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface> MakeRpcRecordingInterceptor(
    std::shared_ptr<record::FlightRecorder> recorder);

//! s as a JSON string literal, quotes included (control characters as \u00XX).
std::string JsonQuote(std::string_view s);

}  // namespace armplan::rpc
