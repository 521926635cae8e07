// hoifit: whole-file reads, atomic writes and directory listings. Every failure is a
// hoifit::Error (BadInput) whose message starts with the path: "<path>: <problem>".
#pragma once
#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace hoifit {

// Largest file read_file accepts unless told otherwise (1 GiB).
inline constexpr std::uint64_t kDefaultMaxFileBytes = std::uint64_t{1} << 30;

// The whole content of `path`. Errors: "no such file", "is a directory", "cannot open (...)",
// "cannot read (...)", "too large (N bytes, limit M)" (or "(more than M bytes)" for a file
// whose size is not known in advance, such as a pipe).
std::string read_file(const std::filesystem::path& path,
                      std::uint64_t max_bytes = kDefaultMaxFileBytes);

// Replaces `path` with `bytes` so that readers see either the old file or the complete new
// one: writes `<path>.tmp.<pid>` in the same directory, fsyncs it, renames it over `path`
// and fsyncs the directory. On failure the temporary file is removed and `path` is left as
// it was. Two threads of one process must not write the same path at the same time (they
// would share the temporary name).
void write_file_atomic(const std::filesystem::path& path, std::string_view bytes);

// Replaces the folder `dest` whole: fill(temp) writes the new folder's content into
// `temp`, a new hidden folder beside dest (".<name>.tmp.<pid>.<n>"), which then takes
// dest's place, in one rename (RENAME_EXCHANGE) where the file system has it, else two;
// the old folder is removed afterwards and the parent directory synced. If fill throws or
// the swap fails, temp is removed and dest is left as it was. Files fill writes should be
// written with write_file_atomic (synced) to be durable. Errors: "<dest>: cannot create
// temporary folder ...", "cannot replace (...)", "cannot rename ...", and fill's own.
void write_folder_atomic(const std::filesystem::path& dest,
                         const std::function<void(const std::filesystem::path& temp)>& fill);

// Makes the renames into `dir` durable (fsync of the directory). A file system that cannot
// sync directories (EINVAL, ENOTSUP, ENOSYS: some network and FUSE mounts) is not an error;
// others are Error (BadInput) "<dir>: cannot open the directory (...)" or "cannot sync the
// directory (...)".
void sync_directory(const std::filesystem::path& dir);

// write_file_atomic of value.dump(2) followed by a newline. A string that is not valid
// UTF-8 cannot be serialised and throws Error (Internal) naming the path.
void write_json_atomic(const std::filesystem::path& path, const nlohmann::json& value);

// `text` in single quotes for an error message that echoes file content: backslashes and
// bytes outside printable ASCII become \xNN, and text longer than max_chars is cut off
// with "...".
std::string quote_excerpt(std::string_view text, std::size_t max_chars = 32);

// Natural order of file names: runs of digits compare by numeric value ("frame2" <
// "frame10"), everything else byte by byte. Names that differ only in leading zeros
// ("f01", "f1") fall back to plain byte order, so the order is total.
bool natural_less(std::string_view a, std::string_view b);

// A hidden name (".name", e.g. macOS's "._0001.jpg" or ".ipynb_checkpoints") or an empty
// one: never a dataset's file or folder (the reference's globs skip them too).
inline bool hidden_name(std::string_view name) { return name.empty() || name[0] == '.'; }

// Throws bad_input "<dir>: no such directory" / "cannot list (...)" / "not a directory"
// unless dir is a directory that can be listed.
void require_directory(const std::filesystem::path& dir);

// The regular files (symbolic links followed) directly in `dir` whose names end with
// `suffix`, hidden ones (".name") left out, as dir / name, in natural_less order of the
// names. Errors: "no such directory",
// "not a directory", "cannot list (...)".
std::vector<std::filesystem::path> list_files(const std::filesystem::path& dir,
                                              std::string_view suffix);

// The sub-directories (symbolic links followed) directly in `dir`, hidden ones left out,
// as dir / name, in natural_less order of the names (a dataset's category and video
// folders, a results folder's videos). Errors as list_files.
std::vector<std::filesystem::path> list_directories(const std::filesystem::path& dir);

}  // namespace hoifit
