# Plain message structs (no LCM), shared with common/rl.
cher_add_library(messages SOURCES messages.cc)

# LCM codecs, safe decoding, weights fragmentation and the transport seam over real LCM.
cher_add_library(transport
  SOURCES codec.cc validation.cc weights.cc channels.cc lcm_transport.cc
  PUBLIC_DEPS cher::messages cher::lcmtypes cher::util)
