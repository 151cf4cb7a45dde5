"""Parsing MAVLink that arrives over UDP, for the sim's MAVLink endpoint and the bridge's FCU link alike."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2


def parse_datagram(parser: mavlink2.MAVLink, data: bytes) -> list:
    """The messages in one UDP datagram, parsed by ``parser`` from an empty buffer.

    A datagram holds whole frames, so bytes left from a truncated frame in the previous one are dropped: otherwise
    they would swallow the start of this datagram's first frame. pymavlink may raise on malformed input even with
    ``robust_parsing``; the caller decides what that costs.
    """
    parser.buf = bytearray()
    parser.buf_index = 0
    parser.expected_length = mavlink2.HEADER_LEN_V1 + 2
    parser.have_prefix_error = False
    return parser.parse_buffer(data) or []
