"""Verification of predictions against what happened: radiosonde ascents
(``sounding``, ``season``)."""
