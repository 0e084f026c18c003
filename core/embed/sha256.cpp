#include "core/embed/sha256.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include <openssl/evp.h>

#include "core/util/error.h"

namespace reef {

namespace {
EVP_MD_CTX* ctx(void* p) { return static_cast<EVP_MD_CTX*>(p); }
}  // namespace

Sha256::Sha256() : m_ctx(EVP_MD_CTX_new()) {
  REEF_CHECK(m_ctx && EVP_DigestInit_ex(ctx(m_ctx), EVP_sha256(), nullptr) == 1, "SHA-256: OpenSSL could not start a digest");
}

Sha256::~Sha256() { EVP_MD_CTX_free(ctx(m_ctx)); }

void Sha256::update(const void* data, std::size_t size) {
  REEF_CHECK(!m_done, "internal: Sha256::update after digest()");
  if (size) REEF_CHECK(EVP_DigestUpdate(ctx(m_ctx), data, size) == 1, "SHA-256: OpenSSL digest update failed");
}

std::array<std::uint8_t, 32> Sha256::digest() {
  REEF_CHECK(!m_done, "internal: Sha256::digest called twice");
  m_done = true;
  std::array<std::uint8_t, 32> out{};
  unsigned int len = 0;
  REEF_CHECK(EVP_DigestFinal_ex(ctx(m_ctx), out.data(), &len) == 1 && len == out.size(), "SHA-256: OpenSSL digest failed");
  return out;
}

std::string Sha256::hex() {
  auto d = digest();
  static const char* digits = "0123456789abcdef";
  std::string s;
  for (auto b : d) {
    s += digits[b >> 4];
    s += digits[b & 15];
  }
  return s;
}

std::string sha256Hex(const std::string& bytes) {
  Sha256 h;
  h.update(bytes);
  return h.hex();
}

std::string sha256File(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) REEF_FAIL(path, ": ", std::strerror(errno));
  Sha256 h;
  std::uint8_t buf[1 << 16];
  for (;;) {
    std::size_t n = std::fread(buf, 1, sizeof buf, f);
    if (n > 0) h.update(buf, n);
    if (n < sizeof buf) break;
  }
  bool bad = std::ferror(f) != 0;
  std::fclose(f);
  REEF_CHECK(!bad, path, ": read error");
  return h.hex();
}

}  // namespace reef
