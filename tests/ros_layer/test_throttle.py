"""icub_ros.throttle: one warning per kind per period."""
from icub_ros.throttle import ThrottledWarnings


class Logger:
    def __init__(self):
        self.lines = []

    def warning(self, text):
        self.lines.append(text)


def test_one_warning_per_kind_per_period():
    now = [0.0]
    logger = Logger()
    warn = ThrottledWarnings(logger, period_s=5.0, clock=lambda: now[0]).warn
    assert warn('nan', 'a NaN') and not warn('nan', 'a NaN again')
    assert warn('size', 'a wrong size')          # another kind is not held back
    now[0] = 5.0
    assert warn('nan', 'a NaN later')
    assert logger.lines == ['a NaN', 'a wrong size', 'a NaN later']
