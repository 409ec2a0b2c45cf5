"""The control law, eq. (57): its four terms, the law that sums them, saturation, and the controllers
(exact, perceiving, ORCA) that feed it a snapshot of what each robot knows."""
