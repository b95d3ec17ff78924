"""Topic names, QoS, frames and message <-> core conversions for SANGO."""
