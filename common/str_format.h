// StrFormat: printf-style formatting into a std::string, sized to fit (never truncated). The
// compiler checks the arguments against the format (-Wformat), as it does for printf.
//
//   return OutOfRangeError(StrFormat("target %.3f m from the shoulder; the arm reaches %.3f m",
//                                    distance_m, reach_m));
#pragma once

#include <string>

namespace armplan {

std::string StrFormat(const char* format, ...) __attribute__((format(printf, 1, 2)));

}  // namespace armplan
