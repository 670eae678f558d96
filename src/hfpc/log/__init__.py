"""Episode logs: one MCAP file per episode, written with foxglove-sdk (:mod:`hfpc.log.writer`),
read back with the ``mcap`` reader (:mod:`hfpc.log.reader`)."""
