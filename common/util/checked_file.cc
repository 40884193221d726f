#include "common/util/checked_file.h"

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>

#include "common/util/check.h"
#include "common/util/crc32c.h"

namespace cher {
namespace {

constexpr std::string_view kMagic = "cher-checked-file-v1\n";
constexpr std::string_view kEnd = "end";
// a section name is a short identifier; anything longer is damage
constexpr uint32_t kMaxNameBytes = 64;

template <typename T>
void Append(std::string* out, T value) {
  char raw[sizeof(T)];
  std::memcpy(raw, &value, sizeof(T));
  out->append(raw, sizeof(T));
}

class Cursor {
 public:
  Cursor(std::string_view bytes, const std::string& what) : bytes_(bytes), what_(what) {}
  template <typename T>
  T Read(const std::string& part) {
    Need(sizeof(T), part);
    T value;
    std::memcpy(&value, bytes_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return value;
  }
  std::string_view Take(uint64_t n, const std::string& part) {
    Need(n, part);
    std::string_view out = bytes_.substr(at_, n);
    at_ += n;
    return out;
  }
  size_t at() const { return at_; }
  size_t left() const { return bytes_.size() - at_; }

 private:
  void Need(uint64_t n, const std::string& part) {
    CHER_THROW_UNLESS(n <= left(), what_, " is truncated: ", part, " at byte ", at_, " needs ", n,
                      " bytes, ", left(), " remain");
  }
  std::string_view bytes_;
  const std::string& what_;
  size_t at_ = 0;
};

// over the name, the length and the bytes, so a renamed section fails too
uint32_t SectionCrc(const std::string& name, std::string_view bytes) {
  std::string head = name;
  Append<uint64_t>(&head, bytes.size());
  return Crc32c(bytes, Crc32c(head));
}

}  // namespace

std::string EncodeSections(const std::vector<FileSection>& sections) {
  std::string out(kMagic);
  for (const FileSection& s : sections) {
    CHER_DEMAND(!s.name.empty() && s.name.size() <= kMaxNameBytes && s.name != kEnd);
    Append<uint32_t>(&out, static_cast<uint32_t>(s.name.size()));
    out += s.name;
    Append<uint64_t>(&out, s.bytes.size());
    Append<uint32_t>(&out, SectionCrc(s.name, s.bytes));
    out += s.bytes;
  }
  Append<uint32_t>(&out, static_cast<uint32_t>(kEnd.size()));
  out += kEnd;
  return out;
}

bool IsCheckedFile(std::string_view bytes) { return bytes.substr(0, kMagic.size()) == kMagic; }

std::vector<FileSection> DecodeSections(std::string_view bytes, const std::string& what) {
  CHER_THROW_UNLESS(IsCheckedFile(bytes), what, " is not a checked file (it does not begin with '",
                    kMagic.substr(0, kMagic.size() - 1), "')");
  Cursor in(bytes, what);
  in.Take(kMagic.size(), "the magic line");
  std::vector<FileSection> sections;
  for (;;) {
    const size_t at = in.at();
    const uint32_t name_bytes = in.Read<uint32_t>("a section name's length");
    CHER_THROW_UNLESS(name_bytes > 0 && name_bytes <= kMaxNameBytes, what,
                      " is damaged: a section name of ", name_bytes, " bytes at byte ", at);
    const std::string name(in.Take(name_bytes, "a section name"));
    if (name == kEnd) break;
    const uint64_t size = in.Read<uint64_t>("section '" + name + "''s length");
    const uint32_t crc = in.Read<uint32_t>("section '" + name + "''s checksum");
    FileSection section{name, in.Take(size, "section '" + name + "'")};
    const uint32_t actual = SectionCrc(section.name, section.bytes);
    if (actual != crc) {
      char text[64];
      std::snprintf(text, sizeof text, " (CRC-32C 0x%08X stored, 0x%08X of the bytes)", crc,
                    actual);
      CHER_THROW_UNLESS(false, what, " fails its checksum in section '", name, "' (",
                        section.bytes.size(), " bytes from byte ", in.at() - size, ")", text);
    }
    sections.push_back(std::move(section));
  }
  CHER_THROW_UNLESS(in.left() == 0, what, " has ", in.left(), " bytes after its end");
  return sections;
}

std::string ReadWholeFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  CHER_THROW_UNLESS(in.good(), "cannot open ", path, ": ", std::strerror(errno));
  std::ostringstream out;
  out << in.rdbuf();
  CHER_THROW_UNLESS(!in.bad(), "cannot read ", path, ": ", std::strerror(errno));
  return out.str();
}

ViewStream::Buffer::Buffer(std::string_view bytes) {
  char* begin = const_cast<char*>(bytes.data());  // a get area is only read
  setg(begin, begin, begin + bytes.size());
}

std::streambuf::pos_type ViewStream::Buffer::seekoff(off_type offset, std::ios_base::seekdir from,
                                                     std::ios_base::openmode) {
  char* base = from == std::ios_base::beg ? eback() : from == std::ios_base::cur ? gptr() : egptr();
  char* target = base + offset;
  if (target < eback() || target > egptr()) return pos_type(off_type(-1));
  setg(eback(), target, egptr());
  return pos_type(target - eback());
}

std::streambuf::pos_type ViewStream::Buffer::seekpos(pos_type position,
                                                     std::ios_base::openmode which) {
  return seekoff(off_type(position), std::ios_base::beg, which);
}

ViewStream::ViewStream(std::string_view bytes) : std::istream(nullptr), buffer_(bytes) {
  rdbuf(&buffer_);
}

const FileSection& SectionNamed(const std::vector<FileSection>& sections, const std::string& name,
                                const std::string& what) {
  for (const FileSection& s : sections) {
    if (s.name == name) return s;
  }
  CHER_THROW_UNLESS(false, what, " has no section '", name, "'");
  return sections.front();  // not reached
}

}  // namespace cher
