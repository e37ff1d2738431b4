"""The command-line shell: ``pbrmodels`` (:mod:`~pbrmodels.shell.cli`: the failure handling every command gets) and one module per command (:mod:`pbrmodels.shell.commands`).

It uses everything; nothing else imports it.
"""
