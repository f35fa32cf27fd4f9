"""The comparison report (`build.build_report`): a first page and one detail page per section,
from committed run records and study data; it computes nothing of its own."""
