"""``python -m mbcdr_pin.device``: print the example datagrams of ``docs/protocol.md``."""

from .protocol import example_messages, hexdump

for message in example_messages():
    print(f"{type(message).__name__} (m = {message.m}, {message.size} bytes)")
    print(hexdump(message.encode()))
