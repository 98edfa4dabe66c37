// Status values: how every fallible call in lwit reports what went wrong.
// No exceptions anywhere in the runtime; a Status carries a code and a short,
// human-readable message that names the field, tensor or input at fault.
#pragma once

#include <cstddef>

#include "lwit/export.h"

namespace lwit {

enum class StatusCode : int {
  kOk = 0,
  kInvalidArgument,  // a caller-supplied value is wrong (null pointer, bad size, bad text)
  kBadModel,         // the weight file is truncated, corrupted or inconsistent
  kSizeMismatch,     // the weight file was built for other sizes than this build
  kWorkspaceTooSmall,
  kBadInput,         // frames, detections or episode content are invalid
  kEpisodeDone,      // a step was asked for after the last instruction completed
  kInternal,
};

// [[nodiscard]]: an ignored status is a compile error in -Werror builds. (Declared apart
// from the definition: GCC takes no C++ attribute after LWIT_API's __attribute__.)
struct [[nodiscard]] Status;
struct LWIT_API Status {
  StatusCode code = StatusCode::kOk;
  char message[200] = {};

  bool ok() const { return code == StatusCode::kOk; }
  static Status Ok() { return Status(); }
  // printf-style message; never allocates.
  static Status Error(StatusCode code, const char* format, ...)
#if defined(__GNUC__)
      __attribute__((format(printf, 2, 3)))
#endif
      ;
};

LWIT_API const char* status_code_name(StatusCode code);

}  // namespace lwit

// Propagate a failed Status to the caller.
#define LWIT_RETURN_IF_ERROR(expr)         \
  do {                                     \
    ::lwit::Status lwit_status_ = (expr);  \
    if (!lwit_status_.ok()) return lwit_status_; \
  } while (0)
