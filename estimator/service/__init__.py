"""The estimator as a CAN service: the fixed-step loop and what it needs around it.

``ratekeeper``  absolute-deadline scheduling and lateness statistics;
``bus``         where the bus settings come from, and a bus link that reconnects;
``sdnotify``    systemd notifications (READY, WATCHDOG, STATUS);
``loop``        :class:`~estimator.service.loop.Service`: decoder -> estimator -> encoder;
``replay``      the same service driven by a python-can log in the log's time.
"""
