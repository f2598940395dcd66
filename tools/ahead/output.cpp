#include "tools/ahead/output.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace ahead::cli {

std::string output_folder_error(const std::string& path) {
  if (path.empty()) return "";
  const auto parent = std::filesystem::absolute(path).parent_path();
  return std::filesystem::is_directory(parent) ? "" : "output folder " + parent.string() + " does not exist";
}

bool write_file_atomically(const std::string& path, std::string_view content, std::string& error) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) {
      error = "cannot write " + path + ": " + std::strerror(errno);
      return false;
    }
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
    out.flush();
    if (!out) {
      error = "cannot write " + path + ": write failed";
      std::remove(tmp.c_str());
      return false;
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    error = "cannot write " + path + ": " + ec.message();
    std::remove(tmp.c_str());
    return false;
  }
  return true;
}

bool write_json_file(const std::string& path, const nlohmann::json& value, std::string& error) {
  return write_file_atomically(path, value.dump(2) + "\n", error);
}

}  // namespace ahead::cli
