// Bearer-token checks for armplan.v1.ArmPlanner calls: a server interceptor decides, handlers
// consult its verdict (gRPC 1.51 server interceptors cannot fail a call or skip its handler).
//
//   builder.experimental().SetInterceptorCreators(MakeTokenInterceptors(token));
//   ...in a handler, before any work:
//   if (Status s = CallAuthorized(ctx); !s.ok()) return reactor->Finish(ToGrpcStatus(s));
#pragma once

#include <grpcpp/support/server_interceptor.h>

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"

namespace armplan::rpc {

//! The policy, by full method name ("/armplan.v1.ArmPlanner/Grab"): every armplan.v1.ArmPlanner
//! method needs the token except Stop (stopping the arm must never be refused); health and
//! reflection stay open.
bool MethodNeedsToken(std::string_view full_method);

//! Equal contents in time that depends only on the lengths, not on where they first differ.
bool ConstantTimeEquals(std::string_view a, std::string_view b);

//! A token read from a file (trailing whitespace and newline dropped): expected 16..4096
//! printable ASCII characters without spaces (a gRPC metadata value).
StatusOr<std::string> ReadTokenFile(const std::string& path);
//! The same checks for a token given another way (the environment).
Status ValidateToken(std::string_view token, std::string_view source);

//! One interceptor factory that checks "authorization: Bearer <token>" on every call. The
//! interceptor records its verdict for the handler (CallAuthorized) and, for a refused call,
//! replaces whatever status is sent with UNAUTHENTICATED.
std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>>
MakeTokenInterceptors(std::string token);

//! UNAUTHENTICATED when the token interceptor refused this call, OK otherwise (no token set, an
//! open method, or the right token). Every handler that acts calls it before doing anything.
Status CallAuthorized(const grpc::ServerContextBase* ctx);

}  // namespace armplan::rpc
