# Plain message structs (no LCM), shared with common/rl.
cher_add_library(messages SOURCES messages.cc)
