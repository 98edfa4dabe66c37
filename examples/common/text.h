// Text checks for lwit_io: UTF-8 validity (the JSON reader's strings), and making a text safe
// to echo in a one-line message (stderr) or an output line (stdout).
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace lwit_io {

// Length of the valid UTF-8 sequence starting at s[0] (1..4), or 0 when s does not start
// with one: overlong forms, surrogates (U+D800..U+DFFF), code points above U+10FFFF, stray
// continuation bytes and truncated sequences are invalid.
std::size_t utf8_sequence_length(const unsigned char* s, std::size_t available);

bool is_valid_utf8(std::string_view s);

// s with everything that could break a line or drive a terminal escaped: C0 controls and
// DEL as \n, \t, \r or \xNN; C1 controls (U+0080..U+009F) and U+2028/U+2029 as \u{NNNN};
// bytes that are not valid UTF-8 as \xNN; a backslash as \\ (so the text stays readable
// without ambiguity). Valid printable UTF-8 is kept as it is.
std::string escape_for_line(std::string_view s);

// escape_for_line(s) in single quotes: for names (keys, views, paths) inside messages.
std::string quoted(std::string_view s);

}  // namespace lwit_io
