#include "common/transport/wire_reader.h"

#include <cstdio>

#include "common/messages/message_fields.h"
#include "common/transport/wire_format.h"
#include "common/util/check.h"

namespace cher::transport::internal {

std::string Quote(std::string_view text) {
  std::string out = "'";
  size_t shown = 0;
  for (const char c : text) {
    if (++shown > 48) {
      out += "...";
      break;
    }
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u < 0x7f && c != '\\' && c != '\'') {
      out += c;
    } else {
      char esc[8];
      std::snprintf(esc, sizeof(esc), "\\x%02x", u);
      out += esc;
    }
  }
  return out + "'";
}

std::string Hex(uint64_t value) {
  char text[24];
  std::snprintf(text, sizeof(text), "0x%016llx", static_cast<unsigned long long>(value));
  return text;
}

size_t ElementSize(WireKind kind) {
  switch (kind) {
    case WireKind::kFingerprint:
    case WireKind::kInt64:
    case WireKind::kFloat64:
      return 8;
    case WireKind::kInt32:
    case WireKind::kFloat32:
    case WireKind::kCount:
    case WireKind::kDimension:
    case WireKind::kStringLength:
      return 4;
    case WireKind::kInt8:
    case WireKind::kByte:
    case WireKind::kStringBytes:
      return 1;
  }
  return 1;
}

const char* KnownTypeName(uint64_t hash) {
  const char* name = nullptr;
  std::apply(
      [&](auto... description) {
        ((hash == fd::LcmFingerprint<decltype(description)>()
              ? (name = decltype(description)::kLcmName.data(), true)
              : false) ||
         ...);
      },
      fd::AllFields{});
  return name;
}

int64_t LimitValue(const Limits& limits, fd::Limit limit) {
  switch (limit) {
    case fd::Limit::kNone:
      return std::numeric_limits<int64_t>::max();
    case fd::Limit::kChunkSteps:
      return limits.max_chunk_steps;
    case fd::Limit::kDim:
      return limits.max_dim;
    case fd::Limit::kImageBytes:
      return limits.max_image_bytes;
    case fd::Limit::kNamedValues:
      return limits.max_named_values;
    case fd::Limit::kActors:
      return limits.max_actors;
    case fd::Limit::kIngestChunks:
      return limits.max_ingest_chunks;
    case fd::Limit::kNets:
      return limits.max_nets;
    case fd::Limit::kFragments:
      return limits.max_fragments;
    case fd::Limit::kFragmentPayload:
      return kMaxFragmentPayload;  // fixed by the format: a fragment fits one datagram
    case fd::Limit::kName:
      return limits.max_name_bytes;
    case fd::Limit::kText:
      return limits.max_text_bytes;
  }
  return 0;
}

std::optional<int32_t> ExpectedDimension(const Expectations& expect, std::string_view name) {
  if (!expect.dims) return std::nullopt;
  const ExpectedDims& dims = *expect.dims;
  if (name == "obs_dim") return dims.obs_dim;
  if (name == "context_dim") return dims.context_dim;
  if (name == "goal_dim") return dims.goal_dim;
  if (name == "action_dim") return dims.action_dim;
  if (name == "image_bytes") return dims.image_bytes;
  CHER_THROW_UNLESS(false, "no expected dimension is called '", name, "'");
  return std::nullopt;
}

void CheckText(Checker& c, const char* name, const fd::Checks& k, const std::string& text,
               int64_t max_chars) {
  if (static_cast<int64_t>(text.size()) > max_chars) {
    c.Range(Cat(name, " length").c_str(), static_cast<int64_t>(text.size()), 0, max_chars);
  }
  if (k.non_empty && text.empty()) {
    c.Fail(RejectReason::kRange, Cat(name, " is empty, expected a name"));
  }
  if (k.one_of != nullptr) c.OneOf(name, text, {k.one_of, k.one_of_count});
}

void DemandNoNul(const std::string& text, std::string_view type, const char* field) {
  CHER_THROW_UNLESS(text.find('\0') == std::string::npos, type, " ", field,
                    " holds a NUL at character ", text.find('\0'), "; LCM strings cannot");
}

}  // namespace cher::transport::internal
