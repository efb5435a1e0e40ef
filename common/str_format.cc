// StrFormat: vsnprintf twice, once to measure and once to write.
#include "common/str_format.h"

#include <cstdarg>
#include <cstdio>

namespace armplan {

std::string StrFormat(const char* format, ...) {
  std::va_list args;
  va_start(args, format);
  std::va_list measure;
  va_copy(measure, args);
  const int size = std::vsnprintf(nullptr, 0, format, measure);
  va_end(measure);
  std::string out;
  if (size > 0) {
    out.resize(static_cast<std::size_t>(size));
    // C++11 strings hold size() + 1 chars, so the terminating NUL has room.
    std::vsnprintf(out.data(), out.size() + 1, format, args);
  }
  va_end(args);
  return out;
}

}  // namespace armplan
