# LCM coding from the messages' descriptions, safe decoding, weights fragmentation, the transport seam over real LCM, and the
# eventlog reader with the journal's seals.
cher_add_library(transport
  SOURCES codec.cc validation.cc wire_reader.cc weights.cc channels.cc lcm_transport.cc
          event_log.cc wire_types.cc refusal_report.cc frame_fit.cc
  PUBLIC_DEPS cher::messages cher::util cher::lcm)
