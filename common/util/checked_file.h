#pragma once
/// @file
/// Files of named sections, each with its length and CRC-32C, so that a damaged file is refused
/// naming the section rather than read into a learner (checkpoints, DESIGN.md §5). The layout:
/// the magic line "cher-checked-file-v1\n", then per section a 4-byte name length, the name, an
/// 8-byte length, a 4-byte CRC-32C (of the name, the length and the bytes) and the bytes
/// (integers little-endian), then the name "end".

#include <istream>
#include <streambuf>
#include <string>
#include <string_view>
#include <vector>

namespace cher {

/// One named part of a checked file; its bytes are a view into the buffer it was written from
/// or decoded out of.
struct FileSection {
  std::string name;
  std::string_view bytes;
};

/// The file's bytes for `sections`.
std::string EncodeSections(const std::vector<FileSection>& sections);

/// Whether `bytes` begin as a checked file does.
bool IsCheckedFile(std::string_view bytes);

/// The sections of `bytes` (views into it), every checksum verified.
/// @throws cher::Error naming `what` (the file's path) and the first section that is truncated,
/// malformed or fails its checksum.
std::vector<FileSection> DecodeSections(std::string_view bytes, const std::string& what);

/// The whole file at `path`. @throws cher::Error naming the path and errno.
std::string ReadWholeFile(const std::string& path);

/// An input stream over `bytes` (no copy), for readers that take a std::istream.
class ViewStream : public std::istream {
 public:
  explicit ViewStream(std::string_view bytes);

 private:
  struct Buffer : std::streambuf {
    explicit Buffer(std::string_view bytes);
    // readers seek back (BinaryReader peeks at array lengths)
    pos_type seekoff(off_type offset, std::ios_base::seekdir from,
                     std::ios_base::openmode which) override;
    pos_type seekpos(pos_type position, std::ios_base::openmode which) override;
  } buffer_;
};

/// The section `name` of `sections`. @throws cher::Error naming `what` when it is missing.
const FileSection& SectionNamed(const std::vector<FileSection>& sections, const std::string& name,
                                const std::string& what);

}  // namespace cher
