"""The cost terms of eq. (11)-(12), one module each: the cost and its analytic gradient."""
