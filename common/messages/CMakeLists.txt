# The plain message structs and their descriptions (no LCM): the vocabulary the learning core,
# the transport and the processes share. Below both rl and transport, so the learning core
# includes no transport header.
cher_add_library(messages SOURCES messages.cc)
