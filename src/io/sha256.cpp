#include "io/sha256.hpp"

#include <openssl/evp.h>

#include <algorithm>
#include <array>
#include <memory>

#include "fmloc/core.hpp"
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

std::string blob_header(std::size_t size) { return "blob " + std::to_string(size) + '\0'; }

// One digest computed over bytes given piece by piece.
class Digest {
 public:
  explicit Digest(const EVP_MD* md) : ctx_(EVP_MD_CTX_new(), EVP_MD_CTX_free) {
    if (!ctx_ || !EVP_DigestInit_ex(ctx_.get(), md, nullptr)) fail();
  }
  void add(const void* bytes, std::size_t size) {
    if (!EVP_DigestUpdate(ctx_.get(), bytes, size)) fail();
  }
  void add(std::string_view bytes) { add(bytes.data(), bytes.size()); }
  std::string hex() {
    std::array<unsigned char, EVP_MAX_MD_SIZE> digest{};
    unsigned int length = 0;
    if (!EVP_DigestFinal_ex(ctx_.get(), digest.data(), &length)) fail();
    return to_hex(digest.data(), length);
  }

 private:
  [[noreturn]] void fail() const { throw Error("OpenSSL's digest failed"); }
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx_;
};

// The digest of the file's bytes (after git's blob header when asked), read through a mapping in
// slices whose pages are dropped once hashed: hashing a 600 MB model does not add 600 MB to the
// resident memory.
std::string file_digest_hex(const std::filesystem::path& file, const EVP_MD* md, bool git_blob = false,
                            const std::stop_token& stop = {}) {
  const MappedFile mapped(file);
  Digest digest(md);
  if (git_blob) digest.add(blob_header(mapped.size()));
  constexpr std::size_t kSlice = 8u << 20;
  for (std::size_t offset = 0; offset < mapped.size(); offset += kSlice) {
    if (stop.stop_requested()) throw Cancelled(file.string() + ": hashing stopped");
    const std::size_t length = std::min(kSlice, mapped.size() - offset);
    digest.add(mapped.data() + offset, length);
    mapped.release(offset, length);
  }
  return digest.hex();
}

}  // namespace

std::string sha256_hex(std::string_view bytes) {
  Digest digest(EVP_sha256());
  digest.add(bytes);
  return digest.hex();
}

std::string sha256_file_hex(const std::filesystem::path& file, std::stop_token stop) {
  return file_digest_hex(file, EVP_sha256(), false, stop);
}

std::string git_blob_sha1_hex(std::string_view bytes) {
  // The header and the bytes are hashed one after the other, so the file is never copied.
  Digest digest(EVP_sha1());
  digest.add(blob_header(bytes.size()));
  digest.add(bytes);
  return digest.hex();
}

std::string git_blob_sha1_file_hex(const std::filesystem::path& file) { return file_digest_hex(file, EVP_sha1(), true); }

}  // namespace fmloc
