"""Fake of ``quanser.common``: the error base class and the error-message table."""

#: The messages of the Quanser error codes the fake board raises (quanser_errors.h).
MESSAGES = {
    4: "One of the arguments is invalid.",
    41: "Unable to receive data over a connection.",
    63: "The state is invalid. It may have already been unregistered.",
    88: "The given t_card handle is not a valid card.",
    105: "An invalid task handle was passed as an argument to a HIL function.",
    108: "An operating system specific kernel-level driver for the specified card could not be "
         "found. The card or driver may not be installed.",
    109: "The board is in use by another process and the board-specific driver does not support "
         "multi-process access to the card.",
    111: "For a read operation, the buffer has overflowed. For a write operation, there is no "
         "more data left in the buffer. The sampling frequency is too fast for the rate at "
         "which data is being read from or written to the buffer.",
    121: "One of the analog input channels that was specified is not a valid channel number.",
    124: "One of the encoder input channels that was specified is not a valid channel number.",
    133: "One of the analog output channels that was specified is not a valid channel number.",
    139: "One of the digital output channels that was specified is not a valid channel number.",
    144: "The specified clock is not supported by the board-specific HIL driver for this board.",
    145: "The specified hardware clock is already in use for another operation.",
    149: "The clock frequency specified is negative or zero. The clock frequency must be "
         "positive.",
    150: "The clock frequency is too high for the specified clock.",
    159: "The number of samples requested in the read or write operation is more than the "
         "number of samples being buffered by the task.",
    160: "Analog input channels have been specified but not enough buffer space has been "
         "provided for the read operation.",
    161: "Encoder input channels have been specified but not enough buffer space has been "
         "provided for the read operation.",
    179: "The specified board type is not recognized. Please install the board-specific HIL "
         "driver for this board type.",
    320: "The specified number of samples in the buffer is invalid.",
    397: "The specified analog input range is invalid.",
    398: "The specified analog output range is invalid.",
    436: "The specified encoder quadrature mode is invalid.",
    601: "The analog expiration state must be zero for this card.",
    602: "The digital expiration state must be tristate for this card.",
    614: "The analog and digital expiration states must be configured for the Q8-series "
         "before starting the watchdog.",
}


def get_error_message(locale, error_code, buffer_size=-1):
    """Message of a (negative) Quanser error code."""
    return MESSAGES.get(abs(int(error_code)), f"Unknown error {error_code}.")


class GenericError(Exception):
    """Like Quanser's: carries only the code; ``str()`` is the code."""

    def __init__(self, error_code):
        self.error_code = error_code

    def get_error_message(self, locale=None, buffer_size=-1):
        return get_error_message(locale, self.error_code, buffer_size)
