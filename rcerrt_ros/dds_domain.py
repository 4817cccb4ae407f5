"""
Free DDS domain ids on this machine, found from the UDP ports local participants have bound.

A DDS participant of domain ``d`` binds UDP ports in the domain's block of the RTPS well-known
ports (DDSI-RTPS 2.x, section 9.6.1.1): ``[7400 + 250 d, 7400 + 250 (d + 1))``. A domain none of
whose ports is bound has no local participant, so a run started there cannot talk to, or hear,
other local ROS programs. ``make test`` and ``make demo`` run in such a domain unless
``ROS_DOMAIN_ID`` is set.
"""

from __future__ import annotations

import os
from pathlib import Path

#: Domain ids that are safe on Linux (their ports stay below the ephemeral port range).
DOMAIN_ID_RANGE = range(1, 102)

_PORT_BASE = 7400
_DOMAIN_GAIN = 250


def udp_ports_in_use() -> set[int]:
    """
    Return the local UDP ports bound on this machine, read from /proc/net/udp{,6}.

    Returns:
        The set of bound local port numbers (empty where /proc is not available).
    """
    ports: set[int] = set()
    for table in ('/proc/net/udp', '/proc/net/udp6'):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            if len(fields) > 1 and ':' in fields[1]:
                ports.add(int(fields[1].rsplit(':', 1)[1], 16))
    return ports


def domain_in_use(domain_id: int, ports_in_use: set[int] | None = None) -> bool:
    """
    Tell whether any local DDS participant has bound a port of ``domain_id``.

    Args:
        domain_id: The DDS domain id.
        ports_in_use: Bound UDP ports; read from /proc when None.

    Returns:
        True if a UDP port of the domain's port block is bound.
    """
    ports = udp_ports_in_use() if ports_in_use is None else ports_in_use
    low = _PORT_BASE + _DOMAIN_GAIN * domain_id
    return any(low <= port < low + _DOMAIN_GAIN for port in ports)


def pick_free_domain_id(start: int | None = None) -> int:
    """
    Pick a DDS domain id in 1..101 that no local participant uses.

    The search starts at an offset derived from ``start`` (default: this process id), so
    that runs started at the same moment are unlikely to pick the same id.

    Args:
        start: Seed of the first id tried.

    Returns:
        A free domain id.

    Raises:
        RuntimeError: If every id in the range is in use.
    """
    ports = udp_ports_in_use()
    ids = list(DOMAIN_ID_RANGE)
    offset = (os.getpid() if start is None else start) % len(ids)
    for domain_id in ids[offset:] + ids[:offset]:
        if not domain_in_use(domain_id, ports):
            return domain_id
    raise RuntimeError(f'all DDS domain ids {ids[0]}..{ids[-1]} are in use on this machine')
