#include "core/util/csv.h"

#include "core/util/error.h"

namespace reef {

// RFC 4180 records of a whole text (quoted fields may hold commas, quotes, newlines).
std::vector<std::pair<int, std::vector<std::string>>> csvRecords(const std::string& text, const std::string& what) {
  std::vector<std::pair<int, std::vector<std::string>>> out;
  std::vector<std::string> fields;
  std::string field;
  bool quoted = false, wasQuoted = false, any = false;
  int line = 1, recordLine = 1;
  auto endField = [&] {
    fields.push_back(field);
    field.clear();
    wasQuoted = false;
  };
  auto endRecord = [&] {
    endField();
    if (!(fields.size() == 1 && fields[0].empty())) out.emplace_back(recordLine, fields);
    fields.clear();
    any = false;
  };
  // A UTF-8 byte-order mark (spreadsheets write one) is not part of the first field.
  const size_t start = text.compare(0, 3, "\xef\xbb\xbf") == 0 ? 3 : 0;
  for (size_t i = start; i < text.size(); ++i) {
    char c = text[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < text.size() && text[i + 1] == '"') {
          field += '"';
          ++i;
        } else {
          quoted = false;
        }
      } else {
        if (c == '\n') ++line;
        field += c;
      }
      continue;
    }
    if (!any) recordLine = line;
    any = true;
    if (c == '"') {
      REEF_CHECK(field.empty() && !wasQuoted, what, ":", line, ": a quote inside an unquoted field");
      quoted = wasQuoted = true;
    } else if (c == ',') {
      endField();
    } else if (c == '\n') {
      endRecord();
      ++line;
    } else if (c == '\r') {
      // CRLF line ends
    } else {
      REEF_CHECK(!wasQuoted, what, ":", line, ": text after a closing quote");
      field += c;
    }
  }
  REEF_CHECK(!quoted, what, ": an unterminated quoted field");
  if (any) endRecord();
  return out;
}

}  // namespace reef
