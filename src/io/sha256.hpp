#pragma once
// SHA-256 digests (OpenSSL's libcrypto) as lower-case hex: content hashes of images in a map, model
// identities, cache keys. Also the git blob SHA-1, which the Hugging Face hub gives as the ETag of
// a file stored in git rather than LFS.
#include <filesystem>
#include <stop_token>
#include <string>
#include <string_view>

namespace fmloc {

std::string sha256_hex(std::string_view bytes);
// The digest of the file's bytes; throws fmloc::Error naming a file it cannot read, and
// fmloc::Cancelled when `stop` is requested before the end (checked every 8 MiB).
std::string sha256_file_hex(const std::filesystem::path& file, std::stop_token stop = {});

// git's object id of a blob with these bytes: sha1("blob " + decimal size + "\0" + bytes).
std::string git_blob_sha1_hex(std::string_view bytes);
// The same for the file's bytes; throws fmloc::Error naming a file it cannot read.
std::string git_blob_sha1_file_hex(const std::filesystem::path& file);

}  // namespace fmloc
