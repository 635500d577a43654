"""The rate filter, at home in :mod:`mbcdr_pin.estimation.rate_filter` (its lowest user);
kept here under its earlier name."""

from ..estimation.rate_filter import RateFilter, filtered_rates, settle_ticks

__all__ = ["RateFilter", "filtered_rates", "settle_ticks"]
