#pragma once
// `reefsearch weights fetch`: downloads a weight file and verifies it before it is kept.
//
// Downloading runs `curl` (or, when there is no curl, `wget`) as a subprocess (no shell); file://
// URLs are copied directly, which is how the tests exercise the whole path offline. The download
// goes to a temporary file next to the target and is renamed into place only when
//  1. its SHA-256 starts with the hex digits after the last '-' of the URL's file name (torchvision's
//     convention and check: resnet18-f37072fd.pth must hash to f37072fd...), and/or equals --sha256;
//     a URL without such digits needs --sha256;
//  2. it parses as a resnet18 state dict (every name, shape, finite values; core/embed/resnet18.h).
// Anything else removes the temporary file and throws reef::Error; an existing good target is kept.

#include <cstdint>
#include <string>

#include "core/util/json.h"
#include "core/util/options.h"

namespace reef {

class JobContext;

struct FetchOptions {
  std::string url;     // "" = the official torchvision resnet18 file (kResNet18ImageNetUrl)
  std::string out;     // "" = defaultWeightsPath()'s folder + the URL's file name
  std::string sha256;  // full expected hex SHA-256 (optional when the URL's name carries a prefix)
  bool force = false;  // download even when a verified target already exists
  static const OptionTable<FetchOptions>& table();  // each field bound once (sha256: 64 hex digits or "")
  void check() const;  // the first bad field, as an OptionError whose message starts with its key
};

struct FetchReport {
  std::string url, path, sha256, tool;  // tool: "copy", "curl", "wget" or "" (already present)
  std::int64_t bytes = 0;
  bool alreadyPresent = false;
  std::string verified;  // what was checked, for the user
  Json toJson() const;
};

// The hex digits torchvision expects the file's SHA-256 to start with: from "<name>-<hex>.<ext>"
// at the end of the URL's path; "" when there are none.
std::string hashPrefixFromUrl(const std::string& url);

// Fetches and verifies, see above. Reports progress as "downloading" (total unknown) and honours
// cancellation (the subprocess is killed, nothing is kept).
FetchReport fetchWeights(const FetchOptions& options, JobContext& ctx);

}  // namespace reef
