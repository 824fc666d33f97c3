#pragma once
// Whole-file reads and crash-safe writes, the way fmloc reads and writes its files: write to a
// temporary beside the target, fsync, rename, so that an interrupted run never leaves a
// half-written output that looks complete.
#include <filesystem>
#include <initializer_list>
#include <string>
#include <string_view>

namespace fmloc {

std::string read_file(const std::filesystem::path& path);  // throws fmloc::Error
void write_file_atomic(const std::filesystem::path& path, std::string_view bytes);
// The same for a file made of several pieces, written one after another without joining them.
void write_file_atomic(const std::filesystem::path& path, std::initializer_list<std::string_view> pieces);

}  // namespace fmloc
