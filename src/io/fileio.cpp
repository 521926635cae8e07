// Whole-file reads, atomic writes (temporary file + fsync + rename + directory fsync),
// natural sort and directory listing. POSIX calls are used directly so that each failure
// can be reported with its errno text.
#include "hoifit/fileio.hpp"

#include <fcntl.h>
#include <stdio.h>  // renameat2, RENAME_EXCHANGE (glibc, _GNU_SOURCE)
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <nlohmann/json.hpp>
#include <system_error>

#include "hoifit/error.hpp"

namespace hoifit {
namespace fs = std::filesystem;

namespace {

// Owns a file descriptor; close() reports the close error, the destructor ignores it.
class UniqueFd {
 public:
  explicit UniqueFd(int fd) : fd_(fd) {}
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;
  ~UniqueFd() {
    if (fd_ >= 0) ::close(fd_);
  }
  int get() const { return fd_; }
  // Returns 0 or the errno of close(2).
  int close() {
    const int rc = ::close(fd_);
    fd_ = -1;
    return rc == 0 ? 0 : errno;
  }

 private:
  int fd_;
};

std::string errno_text(int err) { return std::strerror(err); }

bool is_digit(char c) { return c >= '0' && c <= '9'; }

// Compares the natural keys of a and b: <0, 0 or >0. Digit runs compare by value (leading
// zeros ignored, no overflow for any length), other characters as unsigned bytes.
int natural_compare(std::string_view a, std::string_view b) {
  std::size_t i = 0;
  std::size_t j = 0;
  while (i < a.size() && j < b.size()) {
    if (is_digit(a[i]) && is_digit(b[j])) {
      while (i < a.size() && a[i] == '0') ++i;
      while (j < b.size() && b[j] == '0') ++j;
      const std::size_t a_start = i;
      const std::size_t b_start = j;
      while (i < a.size() && is_digit(a[i])) ++i;
      while (j < b.size() && is_digit(b[j])) ++j;
      const std::string_view a_digits = a.substr(a_start, i - a_start);
      const std::string_view b_digits = b.substr(b_start, j - b_start);
      if (a_digits.size() != b_digits.size()) return a_digits.size() < b_digits.size() ? -1 : 1;
      if (const int c = a_digits.compare(b_digits); c != 0) return c;
    } else {
      const auto ca = static_cast<unsigned char>(a[i]);
      const auto cb = static_cast<unsigned char>(b[j]);
      if (ca != cb) return ca < cb ? -1 : 1;
      ++i;
      ++j;
    }
  }
  const bool a_done = i == a.size();
  const bool b_done = j == b.size();
  if (a_done && b_done) return 0;
  return a_done ? -1 : 1;
}

void write_all(int fd, std::string_view bytes, const std::string& name) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd, bytes.data(), bytes.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      throw bad_input(name + ": cannot write (" + errno_text(errno) + ")");
    }
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
}

// sync_directory with errors "<name>: cannot open|sync <what> (...)": `name` the file or
// folder whose rename it makes durable and `what` "its directory", or the directory itself
// and "the directory".
void sync_directory_for(const fs::path& dir, const std::string& name,
                        const char* what = "its directory") {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0)
    throw bad_input(name + ": cannot open " + what + " (" + errno_text(errno) + ")");
  UniqueFd guard(fd);
  // EINVAL, ENOTSUP / EOPNOTSUPP and ENOSYS: the file system does not sync directories (some
  // network and FUSE mounts); the file is complete and in place.
  if (::fsync(fd) != 0 && errno != EINVAL && errno != ENOTSUP && errno != EOPNOTSUPP &&
      errno != ENOSYS) {
    throw bad_input(name + ": cannot sync " + what + " (" + errno_text(errno) + ")");
  }
}

}  // namespace

void sync_directory(const fs::path& dir) {
  sync_directory_for(dir, dir.string(), "the directory");
}

std::string read_file(const fs::path& path, std::uint64_t max_bytes) {
  const std::string name = path.string();
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    if (err == ENOENT || err == ENOTDIR) throw bad_input(name + ": no such file");
    throw bad_input(name + ": cannot open (" + errno_text(err) + ")");
  }
  UniqueFd guard(fd);
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw bad_input(name + ": cannot read (" + errno_text(errno) + ")");
  if (S_ISDIR(st.st_mode)) throw bad_input(name + ": is a directory");
  const bool regular = S_ISREG(st.st_mode);
  const auto known_size = static_cast<std::uint64_t>(st.st_size);
  if (regular && known_size > max_bytes) {
    throw bad_input(name + ": too large (" + std::to_string(known_size) + " bytes, limit " +
                    std::to_string(max_bytes) + ")");
  }

  // Regular files are read in one go (one spare byte notices a file that grew); pipes and
  // files whose size stat does not know (e.g. /proc) grow the buffer as needed.
  constexpr std::size_t kChunk = 1 << 16;
  std::string content(regular ? static_cast<std::size_t>(known_size) + 1 : kChunk, '\0');
  std::size_t used = 0;
  for (;;) {
    if (used == content.size()) content.resize(content.size() * 2);
    const ssize_t n = ::read(fd, content.data() + used, content.size() - used);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw bad_input(name + ": cannot read (" + errno_text(errno) + ")");
    }
    if (n == 0) break;
    used += static_cast<std::size_t>(n);
    if (used > max_bytes) {
      throw bad_input(name + ": too large (more than " + std::to_string(max_bytes) + " bytes)");
    }
  }
  content.resize(used);
  return content;
}

void write_file_atomic(const fs::path& path, std::string_view bytes) {
  const std::string name = path.string();
  fs::path temp = path;
  temp += ".tmp." + std::to_string(::getpid());
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) {
    throw bad_input(name + ": cannot create temporary file " + temp.filename().string() + " (" +
                    errno_text(errno) + ")");
  }
  try {
    UniqueFd file(fd);
    write_all(file.get(), bytes, name);
    if (::fsync(file.get()) != 0)
      throw bad_input(name + ": cannot sync (" + errno_text(errno) + ")");
    if (const int err = file.close(); err != 0) {
      throw bad_input(name + ": cannot write (" + errno_text(err) + ")");
    }
    if (::rename(temp.c_str(), path.c_str()) != 0) {
      throw bad_input(name + ": cannot replace (" + errno_text(errno) + ")");
    }
  } catch (...) {
    ::unlink(temp.c_str());
    throw;
  }
  const fs::path dir = path.parent_path();
  sync_directory_for(dir.empty() ? fs::path(".") : dir, name);
}

namespace {

void rename_or_throw(const fs::path& from, const fs::path& to) {
  if (::rename(from.c_str(), to.c_str()) != 0) {
    throw bad_input(to.string() + ": cannot rename " + from.filename().string() + " to it (" +
                    errno_text(errno) + ")");
  }
}

// Moves the complete folder `temp` to `dest`, replacing any `dest`. On return `temp` holds
// the old folder, if there was one, for the caller to delete.
void install_folder(const fs::path& temp, const fs::path& dest, const fs::path& old_name) {
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(dest, ec))) {
    rename_or_throw(temp, dest);
    return;
  }
  if (::renameat2(AT_FDCWD, temp.c_str(), AT_FDCWD, dest.c_str(), RENAME_EXCHANGE) == 0) return;
  const int err = errno;
  if (err != EINVAL && err != ENOSYS && err != ENOTSUP) {
    throw bad_input(dest.string() + ": cannot replace (" + errno_text(err) + ")");
  }
  rename_or_throw(dest, old_name);
  try {
    rename_or_throw(temp, dest);
  } catch (...) {
    ::rename(old_name.c_str(), dest.c_str());  // best effort: put the old folder back
    throw;
  }
  rename_or_throw(old_name, temp);
}

}  // namespace

void write_folder_atomic(const fs::path& dest, const std::function<void(const fs::path&)>& fill) {
  static std::atomic<unsigned> counter{0};
  const fs::path parent = dest.parent_path().empty() ? fs::path(".") : dest.parent_path();
  const std::string name = dest.filename().string();
  const std::string suffix = "." + std::to_string(::getpid()) + "." + std::to_string(counter++);
  const fs::path temp = parent / ("." + name + ".tmp" + suffix);
  const fs::path old_name = parent / ("." + name + ".old" + suffix);
  std::error_code ec;
  fs::create_directories(temp, ec);
  if (ec) {
    throw bad_input(dest.string() + ": cannot create temporary folder " + temp.string() + " (" +
                    ec.message() + ")");
  }
  try {
    fill(temp);
    install_folder(temp, dest, old_name);
    sync_directory_for(parent, dest.string());
  } catch (...) {
    fs::remove_all(temp, ec);
    throw;
  }
  fs::remove_all(temp, ec);  // the replaced folder, if any
}

void write_json_atomic(const fs::path& path, const nlohmann::json& value) {
  std::string text;
  try {
    text = value.dump(2);
  } catch (const nlohmann::json::exception& e) {
    throw internal_error(path.string() + ": cannot serialise JSON (" + e.what() + ")");
  }
  text += '\n';
  write_file_atomic(path, text);
}

std::string quote_excerpt(std::string_view text, std::size_t max_chars) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out = "'";
  for (std::size_t i = 0; i < text.size() && i < max_chars; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7f && c != '\\') {
      out += static_cast<char>(c);
    } else {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 0xf];
    }
  }
  out += '\'';
  if (text.size() > max_chars) out += "...";
  return out;
}

bool natural_less(std::string_view a, std::string_view b) {
  const int c = natural_compare(a, b);
  return c != 0 ? c < 0 : a < b;
}

void require_directory(const fs::path& dir) {
  const std::string name = dir.string();
  std::error_code ec;
  const fs::file_status status = fs::status(dir, ec);
  if (status.type() == fs::file_type::not_found) throw bad_input(name + ": no such directory");
  if (ec) throw bad_input(name + ": cannot list (" + ec.message() + ")");
  if (!fs::is_directory(status)) throw bad_input(name + ": not a directory");
}

namespace {

// The entries of `dir` (symbolic links followed) with a name that is not hidden and for
// which keep(name, entry) holds, as dir / name in natural_less order of the names. A
// dangling link is neither a file nor a directory (its type query's error is ignored).
template <class Keep>
std::vector<fs::path> list_entries(const fs::path& dir, Keep keep) {
  require_directory(dir);
  std::error_code ec;
  std::vector<std::string> names;
  fs::directory_iterator it(dir, ec);
  for (; !ec && it != fs::directory_iterator(); it.increment(ec)) {
    std::string name = it->path().filename().string();
    if (!hidden_name(name) && keep(name, *it)) names.push_back(std::move(name));
  }
  if (ec) throw bad_input(dir.string() + ": cannot list (" + ec.message() + ")");
  std::sort(names.begin(), names.end(),
            [](const std::string& a, const std::string& b) { return natural_less(a, b); });
  std::vector<fs::path> paths;
  paths.reserve(names.size());
  for (const std::string& name : names) paths.push_back(dir / name);
  return paths;
}

}  // namespace

std::vector<fs::path> list_files(const fs::path& dir, std::string_view suffix) {
  return list_entries(dir, [&](const std::string& name, const fs::directory_entry& entry) {
    std::error_code ec;
    return name.ends_with(suffix) && entry.is_regular_file(ec);
  });
}

std::vector<fs::path> list_directories(const fs::path& dir) {
  return list_entries(dir, [](const std::string&, const fs::directory_entry& entry) {
    std::error_code ec;
    return entry.is_directory(ec);
  });
}

}  // namespace hoifit
