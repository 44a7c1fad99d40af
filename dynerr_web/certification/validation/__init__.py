"""Software validation of the installation (ISO/IEC 17025 §7.11.2; issue 22 items 3, 4).

``manage.py validate_software`` runs the analysis package's published reference cases
(:mod:`analysis.validation`) and the installation checks (:mod:`.identity`), builds the JSON
report and its PAdES-signed PDF (:mod:`.pdf`) and stores a
:class:`~dynerr_web.certification.models.ValidationReport` (:mod:`.services`). The report in
force — the newest passing one made under the software identity running now
(:mod:`.selectors`) — is named by every certificate signed, and the administrators' page
(:mod:`.views`) lists the reports and warns when the software changed since the last pass.
"""
