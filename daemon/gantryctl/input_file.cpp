#include "input_file.hpp"

#include <fstream>
#include <sstream>

namespace gantry::cli {

Result<std::string> read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return Error{ErrorCode::kBadInput, path + ": cannot open file"};
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

}  // namespace gantry::cli
