#include "io/sha256.hpp"

#include <openssl/evp.h>

#include <array>

#include "fmloc/error.hpp"
#include "io/mapped_file.hpp"

namespace fmloc {

std::string sha256_hex(std::string_view bytes) {
  std::array<unsigned char, EVP_MAX_MD_SIZE> digest{};
  unsigned int length = 0;
  if (!EVP_Digest(bytes.data(), bytes.size(), digest.data(), &length, EVP_sha256(), nullptr))
    throw Error("sha256: OpenSSL's digest failed");
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex;
  for (unsigned int i = 0; i < length; ++i) {
    hex += kHex[digest[i] >> 4];
    hex += kHex[digest[i] & 15];
  }
  return hex;
}

std::string sha256_file_hex(const std::filesystem::path& file) {
  const MappedFile mapped(file);
  return sha256_hex({reinterpret_cast<const char*>(mapped.data()), mapped.size()});
}

}  // namespace fmloc
