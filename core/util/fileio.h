#pragma once
// Whole-file reads and atomic writes. Errors name the path and the OS reason.

#include <string>

namespace reef {

// Reads a whole file. Throws reef::Error("<path>: <reason>") when it cannot.
std::string readFile(const std::string& path);
// Writes `bytes` to `path` through a temporary file in the same folder, fsync and rename, so the
// target is either the old file or the complete new one. Throws reef::Error on any failure.
void writeFileAtomic(const std::string& path, const std::string& bytes);
// True when the path exists (file or folder).
bool pathExists(const std::string& path);

}  // namespace reef
