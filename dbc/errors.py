"""One exception tree for the codec (cantools-style: ``Error`` -> ``EncodeError``/``DecodeError``)."""


class CodecError(Exception):
    """Base class of every error raised by the shared codec."""


class DbcError(CodecError):
    """The DBC file breaks a rule the codec relies on (e.g. an E2E message without a CRC signal)."""


class EncodeError(CodecError, ValueError):
    """A signal value cannot be encoded (unknown signal, out of range, missing)."""


class DecodeError(CodecError, ValueError):
    """A frame cannot be decoded (wrong length, bad multiplexer)."""


class UnknownMessageError(CodecError, KeyError):
    """No message of that name, or no message for that CAN identifier."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""
