"""Session-wide test ordering."""


def pytest_collection_modifyitems(session, config, items):
    # the few tests of minutes (marked ``long``: DEM checks that run their own runs on
    # every core) go first, so that with one test process per core (pytest-xdist) the
    # short tests fill in around them instead of the suite ending on one of them alone
    items.sort(key=lambda item: item.get_closest_marker("long") is None)
