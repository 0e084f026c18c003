#pragma once
// SHA-256 (FIPS 180-4), for weight-file checksums (`reefsearch weights fetch`, model provenance).
// Incremental: feed any number of update() calls, then hex() or digest() once.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace reef {

class Sha256 {
 public:
  Sha256();
  void update(const void* data, std::size_t size);
  void update(const std::string& bytes) { update(bytes.data(), bytes.size()); }
  // Finishes the hash; the object must not be updated afterwards.
  std::array<std::uint8_t, 32> digest();
  std::string hex();  // 64 lower-case hex digits

 private:
  void block(const std::uint8_t* p);
  std::uint32_t m_h[8];
  std::uint8_t m_buf[64];
  std::size_t m_bufLen = 0;
  std::uint64_t m_total = 0;
  bool m_done = false;
};

// Convenience: the hex SHA-256 of a byte string / of a whole file (streamed, throws reef::Error
// naming the path when it cannot be read).
std::string sha256Hex(const std::string& bytes);
std::string sha256File(const std::string& path);

}  // namespace reef
