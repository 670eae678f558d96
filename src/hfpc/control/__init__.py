"""The controllers, free of any simulator: the paper's law (:mod:`hfpc.control.law`), the
Raibert-Craig baseline, and the :class:`~hfpc.control.command.Controller` protocol both satisfy."""
