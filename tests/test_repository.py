"""Where runs are submitted: one address, from pyproject.toml, the git remote or an option, and
a submit page that says how to find it when none is known."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from benchmark.errors import BadInputError
from benchmark.site import repository
from benchmark.site.rendering import Renderer


@pytest.mark.parametrize(("remote", "url"), [
    ("git@github.com:acme/hintbench.git", "https://github.com/acme/hintbench"),
    ("https://github.com/acme/hintbench.git", "https://github.com/acme/hintbench"),
    ("https://gitlab.example.org/team/hintbench/", "https://gitlab.example.org/team/hintbench"),
    ("ssh://git@github.com/acme/hintbench.git", "https://github.com/acme/hintbench"),
    ("/srv/git/hintbench.git", None),  # a local path is no web address
    ("", None),
])
def test_a_git_remote_becomes_a_web_address(remote, url):
    assert repository.web_url(remote) == url


@pytest.mark.parametrize("bad", ["github.com/acme/x", "ftp://x.org/r", "https://user:pw@x.org/r",
                                 "https://x.org/a b"])
def test_a_malformed_repository_option_is_refused(bad):
    with pytest.raises(BadInputError, match="give the repository's web address"):
        repository.repository_url(bad)


def test_the_option_wins_and_is_given_back_without_a_trailing_slash():
    assert repository.repository_url("https://github.com/acme/hb/") == "https://github.com/acme/hb"


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_the_checkouts_origin_is_read(tmp_path):
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    assert repository.from_git(tmp_path) is None  # no origin: unknown, not a guess
    subprocess.run(["git", "-C", str(tmp_path), "remote", "add", "origin",
                    "git@github.com:acme/hintbench.git"], check=True)
    assert repository.from_git(tmp_path) == "https://github.com/acme/hintbench"


def test_the_submit_page_links_the_repository_or_says_how_to_find_it():
    render = Renderer()
    known = render("submit.html", "submit.html.j2", guide=None,
                   repository="https://github.com/acme/hintbench")
    assert ('open a pull request against <a href="https://github.com/acme/hintbench">'
            'https://github.com/acme/hintbench</a>') in known
    unknown = render("submit.html", "submit.html.j2", guide=None, repository=None)
    assert "<code>git remote get-url origin</code> names it" in unknown
    assert 'href=""' not in unknown and "pull request against <a" not in unknown
