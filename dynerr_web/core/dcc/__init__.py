"""The PTB Digital Calibration Certificate (DCC 3.3.0, D-SI 2.2.1): the vendored schemas
(``schemas/``, see its README) and validation against them, shared by every context."""
