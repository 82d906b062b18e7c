"""The CAN edge: frames in and out, units, counters and checksums.  Observers know nothing of it."""
