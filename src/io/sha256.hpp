#pragma once
// SHA-256 digests (OpenSSL's libcrypto) as lower-case hex: content hashes of images in a map, model
// identities, cache keys.
#include <filesystem>
#include <string>
#include <string_view>

namespace fmloc {

std::string sha256_hex(std::string_view bytes);
// The digest of the file's bytes; throws fmloc::Error naming a file it cannot read.
std::string sha256_file_hex(const std::filesystem::path& file);

}  // namespace fmloc
