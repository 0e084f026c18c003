#pragma once
// RFC 4180 CSV records of a whole text: quoted fields may hold commas, quotes and newlines; CRLF
// line ends are accepted; blank lines are skipped. Each record comes with the line it starts on.
// Throws reef::Error naming `what` and the line for a quote inside an unquoted field, text after a
// closing quote, or an unterminated quoted field.

#include <string>
#include <utility>
#include <vector>

namespace reef {

std::vector<std::pair<int, std::vector<std::string>>> csvRecords(const std::string& text, const std::string& what);

}  // namespace reef
