"""What the tests share: servers, clients, scripted operators, browsers, waits.

Imported as ``support.<module>`` (the tests folder is on the path, as pytest puts it).
"""
