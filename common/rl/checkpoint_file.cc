#include "common/rl/checkpoint_file.h"

#include <cstdint>
#include <cstring>
#include <filesystem>

#include "common/util/check.h"

namespace cher::rl {
namespace {

constexpr const char* kCore = "learner-core";
constexpr const char* kProcess = "learner-process";

// LearnerCore::Save begins with its tag, written as an int64 length and the characters
bool BeginsWithCoreTag(std::string_view bytes) {
  const std::string_view tag = "cher-learner-checkpoint-v";
  int64_t length = 0;
  if (bytes.size() < sizeof length + tag.size()) return false;
  std::memcpy(&length, bytes.data(), sizeof length);
  return length > static_cast<int64_t>(tag.size()) && length < 64 &&
         bytes.substr(sizeof length, tag.size()) == tag;
}

}  // namespace

CheckpointFile CheckpointFile::Read(const std::string& path) {
  CheckpointFile file;
  file.bytes_ = ReadWholeFile(path);
  const std::string_view all = file.bytes_;
  if (!IsCheckedFile(all)) {
    CHER_THROW_UNLESS(BeginsWithCoreTag(all), path,
                      " is not a cher learner checkpoint (it begins neither with checksummed "
                      "sections nor with a learner's checkpoint tag)");
    file.core_size_ = all.size();
    return file;
  }
  const auto sections = DecodeSections(all, path);
  const FileSection& core = SectionNamed(sections, kCore, path);
  CHER_THROW_UNLESS(BeginsWithCoreTag(core.bytes), path, ": its section '", kCore,
                    "' is not a learner's checkpoint");
  file.checked_ = true;
  file.core_at_ = static_cast<size_t>(core.bytes.data() - all.data());
  file.core_size_ = core.bytes.size();
  for (const FileSection& s : sections) {
    const auto at = static_cast<size_t>(s.bytes.data() - all.data());
    if (s.name == kProcess) {
      file.process_at_ = at;
      file.process_size_ = s.bytes.size();
    } else if (s.name != kCore) {
      file.others_[s.name] = {at, s.bytes.size()};
    }
  }
  return file;
}

std::string_view CheckpointFile::core() const {
  return std::string_view(bytes_).substr(core_at_, core_size_);
}

std::string_view CheckpointFile::process() const {
  return std::string_view(bytes_).substr(process_at_, process_size_);
}

std::optional<std::string_view> CheckpointFile::section(const std::string& name) const {
  const auto it = others_.find(name);
  if (it == others_.end()) return std::nullopt;
  return std::string_view(bytes_).substr(it->second.first, it->second.second);
}

std::optional<std::pair<std::string, CheckpointFile>> FirstGoodCheckpoint(
    const std::vector<std::string>& paths, std::string* refusals) {
  for (const std::string& path : paths) {
    if (!std::filesystem::exists(path)) {
      *refusals += "\n  " + path + ": no such file";
      continue;
    }
    try {
      return std::make_pair(path, CheckpointFile::Read(path));
    } catch (const Error& e) {
      *refusals += std::string("\n  ") + e.what();
    }
  }
  return std::nullopt;
}

std::string EncodeCheckpoint(std::string_view core, std::string_view process,
                             const std::vector<FileSection>& others) {
  std::vector<FileSection> sections = {{kCore, core}};
  if (!process.empty()) sections.push_back({kProcess, process});
  sections.insert(sections.end(), others.begin(), others.end());
  return EncodeSections(sections);
}

}  // namespace cher::rl
