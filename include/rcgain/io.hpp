// File input and output: whole-file reads, atomic writes, content hashes.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace rcgain {

/// The largest input file rcgain reads (64 MiB: its largest real input, a front or a bounds file,
/// is a few hundred kB).
constexpr unsigned long long kMaxInputBytes = 64ull << 20;

/// Reads a whole regular file of at most kMaxInputBytes; a missing or unreadable file, a FIFO, a
/// device or socket, or a larger file is an InputError naming it (never a wait or an allocation
/// failure).
std::string read_file(const std::string& path);

/// Writes `content` to `path` atomically: a temporary file in the same directory, flushed, then
/// renamed over `path`, so a reader sees either the old file or the complete new one. The path
/// "-" writes to standard output.
void write_file_atomic(const std::string& path, const std::string& content);

/// All of one command's outputs together: every (path, content) is written to its temporary file
/// first, and only when all of them succeeded are they renamed into place (on any failure none is
/// left behind). InputError naming the path and the reason.
void write_files_atomic(const std::vector<std::pair<std::string, std::string>>& files);

/// Checks before any work that `path` can be written by write_file_atomic: not a directory, its
/// directory exists and is writable ("-" always can). Throws InputError naming the path and why,
/// so a long computation never ends in an unwritable output.
void check_writable(const std::string& path);

/// SHA-256 of `data` as 64 lower-case hex digits.
std::string sha256_hex(const std::string& data);

}  // namespace rcgain
