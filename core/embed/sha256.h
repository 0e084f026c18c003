#pragma once
// SHA-256, for weight-file checksums (`reefsearch weights fetch`, model provenance, dive packs):
// OpenSSL's libcrypto (EVP), kept out of this header. Incremental: feed any number of update()
// calls, then hex() or digest() once.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace reef {

class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void update(const void* data, std::size_t size);
  void update(const std::string& bytes) { update(bytes.data(), bytes.size()); }
  // Finishes the hash; the object must not be updated afterwards.
  std::array<std::uint8_t, 32> digest();
  std::string hex();  // 64 lower-case hex digits

 private:
  void* m_ctx = nullptr;  // EVP_MD_CTX
  bool m_done = false;
};

// Convenience: the hex SHA-256 of a byte string / of a whole file (streamed, throws reef::Error
// naming the path when it cannot be read).
std::string sha256Hex(const std::string& bytes);
std::string sha256File(const std::string& path);

}  // namespace reef
