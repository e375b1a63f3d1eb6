"""The project's error for bad input: a file, a parameter or a device message.

The CLI turns an :class:`InputError` into a one-line message and exit status 2, so every
module raises it (it is a :class:`ValueError`) for anything a user can get wrong.
"""


class InputError(ValueError):
    """Bad input from a user, a file or a device; the message names the problem."""
