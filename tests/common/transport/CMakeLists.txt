# Transport tests: codecs over memq:// LCM, validation and fuzzing of valid encodings, weights
# reassembly, the LCM transport seam and channel names. One binary; alloc_probe.cc replaces its
# global operator new to measure what decoders allocate.
cher_add_test(transport_test
  SOURCES sample_messages.cc alloc_probe.cc codec_test.cc validation_test.cc
          validation_fuzz_test.cc weights_test.cc lcm_transport_test.cc channels_test.cc
          image_chunk_test.cc fingerprint_test.cc chunk_copies_test.cc
          lcm_gen_agreement_test.cc private_network.cc publish_refusal_test.cc frame_fit_test.cc
  LIBS cher::transport cher::rl cher::lcmtypes)
