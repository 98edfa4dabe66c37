// LWIT_API marks what the lwit libraries export: every public class and free function of
// the headers in include/lwit/. The libraries are compiled with -fvisibility=hidden and
// -fvisibility-inlines-hidden, so a shared liblwit.so exports these and nothing else
// (the runtime's internals stay private to it). Put it on the declaration:
//
//   class LWIT_API Agent { ... };
//   LWIT_API const char* status_code_name(StatusCode code);
//
// Plain structs without out-of-line members and constexpr values need no mark. A static
// library marks the same symbols (linking it into an application's shared library exports
// them from there, as a shared liblwit would).
#pragma once

// Only ELF/Mach-O visibility is handled (GCC, Clang); elsewhere it is empty.
#if defined(__GNUC__) || defined(__clang__)
#define LWIT_API __attribute__((visibility("default")))
#else
#define LWIT_API
#endif
