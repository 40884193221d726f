#pragma once
/// @file
/// Error-reporting macros: throw with a message that says what was expected and what came.

#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace cher {

/// The exception every cher check throws; `what()` holds the full message.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace internal {

/// Concatenates the streamed forms of `parts` into one string.
template <typename... Parts>
std::string Concat(Parts&&... parts) {
  std::ostringstream out;
  (out << ... << std::forward<Parts>(parts));
  return out.str();
}

}  // namespace internal
}  // namespace cher

/// Throws cher::Error built from the remaining arguments when `cond` is false.
#define CHER_THROW_UNLESS(cond, ...)                              \
  do {                                                            \
    if (!(cond)) [[unlikely]] {                                   \
      throw ::cher::Error(::cher::internal::Concat(__VA_ARGS__)); \
    }                                                             \
  } while (false)

/// Always-on invariant check: a failure is a bug in cher, reported with file and line.
#define CHER_DEMAND(cond)                                                                    \
  do {                                                                                       \
    if (!(cond)) [[unlikely]] {                                                              \
      throw ::cher::Error(                                                                   \
          ::cher::internal::Concat(__FILE__, ":", __LINE__, ": invariant failed: ", #cond)); \
    }                                                                                        \
  } while (false)

/// Debug-only invariant check for hot loops; compiled out when NDEBUG is defined.
#ifdef NDEBUG
#define CHER_DCHECK(cond) \
  do {                    \
  } while (false)
#else
#define CHER_DCHECK(cond) CHER_DEMAND(cond)
#endif
