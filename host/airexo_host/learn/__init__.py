"""Learning from demonstrations: datasets from episodes, ACT, VINN, training and deployment.

Only ``synth``, ``tasks`` and ``data`` work without torch; everything else imports it (pip install
'airexo-host[learn]'). Command modules import from here inside ``run()`` so the CLI starts
without the extra.
"""
