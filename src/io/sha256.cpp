#include "io/sha256.hpp"

#include <openssl/evp.h>

#include <array>
#include <memory>

#include "fmloc/error.hpp"
#include "io/mapped_file.hpp"

namespace fmloc {

namespace {

std::string to_hex(const unsigned char* digest, unsigned int length) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex;
  for (unsigned int i = 0; i < length; ++i) {
    hex += kHex[digest[i] >> 4];
    hex += kHex[digest[i] & 15];
  }
  return hex;
}

std::string_view view(const MappedFile& mapped) {
  return {reinterpret_cast<const char*>(mapped.data()), mapped.size()};
}

}  // namespace

std::string sha256_hex(std::string_view bytes) {
  std::array<unsigned char, EVP_MAX_MD_SIZE> digest{};
  unsigned int length = 0;
  if (!EVP_Digest(bytes.data(), bytes.size(), digest.data(), &length, EVP_sha256(), nullptr))
    throw Error("sha256: OpenSSL's digest failed");
  return to_hex(digest.data(), length);
}

std::string sha256_file_hex(const std::filesystem::path& file) {
  const MappedFile mapped(file);
  return sha256_hex(view(mapped));
}

std::string git_blob_sha1_hex(std::string_view bytes) {
  // The header and the bytes are hashed one after the other, so the file is never copied.
  const std::string header = "blob " + std::to_string(bytes.size()) + '\0';
  const std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  std::array<unsigned char, EVP_MAX_MD_SIZE> digest{};
  unsigned int length = 0;
  if (!ctx || !EVP_DigestInit_ex(ctx.get(), EVP_sha1(), nullptr) ||
      !EVP_DigestUpdate(ctx.get(), header.data(), header.size()) ||
      !EVP_DigestUpdate(ctx.get(), bytes.data(), bytes.size()) ||
      !EVP_DigestFinal_ex(ctx.get(), digest.data(), &length))
    throw Error("sha1: OpenSSL's digest failed");
  return to_hex(digest.data(), length);
}

std::string git_blob_sha1_file_hex(const std::filesystem::path& file) {
  const MappedFile mapped(file);
  return git_blob_sha1_hex(view(mapped));
}

}  // namespace fmloc
