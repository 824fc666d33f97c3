#pragma once
// SHA-256 digests (OpenSSL's libcrypto) as lower-case hex: content hashes of images in a map, model
// identities, cache keys. Also the git blob SHA-1, which the Hugging Face hub gives as the ETag of
// a file stored in git rather than LFS.
#include <filesystem>
#include <string>
#include <string_view>

namespace fmloc {

std::string sha256_hex(std::string_view bytes);
// The digest of the file's bytes; throws fmloc::Error naming a file it cannot read.
std::string sha256_file_hex(const std::filesystem::path& file);

// git's object id of a blob with these bytes: sha1("blob " + decimal size + "\0" + bytes).
std::string git_blob_sha1_hex(std::string_view bytes);
// The same for the file's bytes; throws fmloc::Error naming a file it cannot read.
std::string git_blob_sha1_file_hex(const std::filesystem::path& file);

}  // namespace fmloc
