"""Mapping: log-odds occupancy with ray casting, signed distance field, prediction update (issue 4, section 1)."""
