// Output helpers shared by the subcommands: files are written whole or not at all.
#pragma once

#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace ahead::cli {

// Writes content to path via a temporary file and rename(); on failure returns false
// and sets error to a one-line message naming the file.
[[nodiscard]] bool write_file_atomically(const std::string& path, std::string_view content, std::string& error);
// "" when path is empty or its folder exists; else "output folder F does not exist".
std::string output_folder_error(const std::string& path);
[[nodiscard]] bool write_json_file(const std::string& path, const nlohmann::json& value, std::string& error);

// Exit codes of every subcommand.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;   // the run itself failed
inline constexpr int kExitBadInput = 2;  // bad arguments, files or configuration

}  // namespace ahead::cli
