"""The HIL bus contract: ``maxxforce13.dbc`` and the codec both nodes share.

The emulator and the controller import only this package to talk to each other.
"""

from .codec import Codec, Decoded, MessageSpec, Role
from .e2e import E2EReceiver, profile2_crc
from .errors import CodecError, DbcError, DecodeError, EncodeError, UnknownMessageError

__all__ = [
    "Codec",
    "CodecError",
    "DbcError",
    "DecodeError",
    "Decoded",
    "E2EReceiver",
    "EncodeError",
    "MessageSpec",
    "Role",
    "UnknownMessageError",
    "profile2_crc",
]
