// How the module reports errors: Python exceptions carrying lwit's one-line message.
//   ValueError:   the arguments or the model are wrong (lwit's invalid argument, bad input,
//                 bad model file, size mismatch; and the module's own shape/dtype checks)
//   RuntimeError: the call does not fit the agent's state (closed, no episode begun,
//                 episode done) or lwit failed inside (workspace, internal)
//   TypeError:    an argument is not of the documented kind (e.g. a list for an array)
//   OSError:      the model file cannot be opened or mapped
// Exceptions raised from a lwit::Status carry its code's name as the attribute `code`
// ("bad input", "episode done", ..., lwit::status_code_name).
#pragma once

#include <string>

#include "lwit/status.h"

namespace lwit_py {

// Which Python exception a failed Status becomes; state_error: the call was made in a state
// that does not allow it (so an "invalid argument" is a RuntimeError).
[[noreturn]] void raise_status(const lwit::Status& s, bool state_error = false);

[[noreturn]] void raise_value_error(const std::string& message);
[[noreturn]] void raise_type_error(const std::string& message);
[[noreturn]] void raise_runtime_error(const std::string& message);
[[noreturn]] void raise_os_error(const std::string& message);

}  // namespace lwit_py
