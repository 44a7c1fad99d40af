"""The certification context's tables, as the former app ``certificates`` left them.

Every table keeps its name (``Meta.db_table``), so a database migrated before the
contexts (docs/CHANGELOG.md) has nothing to do: all the migrations this one ``replaces``
are recorded there, so Django records this one as applied without running it, and
``certification`` 0002 renames the content types. A new database is created from here.
"""

import django.db.models.deletion
import django.utils.timezone
from django.conf import settings
from django.db import migrations, models


def install_guards(apps, schema_editor):
    """An issued certificate cannot be changed (only revoked) or deleted, and the yearly
    counter only moves up by one (formerly certificates 0003)."""
    from dynerr_web.certification.dbguard import install_guard
    from dynerr_web.certification.models import REVOKE_COLUMNS

    install_guard(
        schema_editor.connection,
        certificate_model=apps.get_model("certification", "Certificate"),
        revoke_columns=REVOKE_COLUMNS,
    )


def remove_guards(apps, schema_editor):
    from dynerr_web.certification.dbguard import unguard_sql

    with schema_editor.connection.cursor() as cur:
        for sql in unguard_sql(schema_editor.connection.vendor):
            cur.execute(sql)


class Migration(migrations.Migration):

    initial = True

    replaces = [
        ("certificates", "0001_initial"),
        ("certificates", "0002_tolerance_freeze_certificate_integrity"),
        ("certificates", "0003_certificate_immutable"),
        ("certificates", "0004_tolerance_fixed_at"),
        ("certificates", "0005_certificate_content_mac"),
        ("certificates", "0006_certificate_state_mac"),
    ]

    dependencies = [
        ('core', '0003_auditentry_append_only'),
        ('lab', '0001_initial'),
        ('registry', '0001_initial'),
        ('testing', '0001_initial'),
        migrations.swappable_dependency(settings.AUTH_USER_MODEL),
    ]

    operations = [
        migrations.CreateModel(
            name='CertificateCounter',
            fields=[
                ('year', models.PositiveIntegerField(primary_key=True, serialize=False)),
                ('last', models.PositiveIntegerField(default=0)),
            ],
            options={
                'verbose_name': 'certificate counter',
                'verbose_name_plural': 'certificate counters',
                'db_table': 'certificates_certificatecounter',
            },
        ),
        migrations.CreateModel(
            name='ImpactReview',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('out_of_tolerance_since', models.DateField()),
                ('decision', models.CharField(choices=[('no_effect', 'no effect on the result'), ('retest', 're-test the device'), ('revoke', 'revoke the certificate')], max_length=12, verbose_name='decision')),
                ('reason', models.TextField(verbose_name='reason')),
                ('signed_name', models.CharField(max_length=200)),
                ('signed_at', models.DateTimeField()),
            ],
            options={
                'verbose_name': 'impact review',
                'verbose_name_plural': 'impact reviews',
                'db_table': 'standards_impactreview',
                'ordering': ['-signed_at'],
            },
        ),
        migrations.CreateModel(
            name='Tolerance',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('name', models.CharField(max_length=160, verbose_name='name')),
                ('preset', models.CharField(blank=True, max_length=60, verbose_name='preset')),
                ('source_clause', models.CharField(blank=True, max_length=300, verbose_name='source clause')),
                ('sigma_limit_deg', models.FloatField(help_text='The limit L that k·σ is compared with (k below).', verbose_name='σ limit, °')),
                ('mean_limit_deg', models.FloatField(blank=True, null=True, verbose_name='|mean| limit, °')),
                ('band_lo_hz', models.FloatField(blank=True, null=True, verbose_name='band from, Hz')),
                ('band_hi_hz', models.FloatField(blank=True, null=True, verbose_name='band to, Hz')),
                ('band_sigma_limit_deg', models.FloatField(blank=True, null=True, verbose_name='σ limit in band, °')),
                ('sigma_factor', models.FloatField(default=1.0, verbose_name='k (limit applies to k·σ)')),
                ('comparison_note', models.CharField(blank=True, max_length=500, verbose_name='how σ is compared')),
                ('decision_rule', models.CharField(choices=[('simple', 'simple acceptance (ILAC-G8 §4.2.1)'), ('guarded', 'guarded acceptance, w = U (ILAC-G8 §4.2.2)'), ('non_binary', 'non-binary: pass / conditional pass / conditional fail / fail')], default='simple', max_length=20, verbose_name='decision rule')),
                ('active', models.BooleanField(default=True)),
                ('created_at', models.DateTimeField(auto_now_add=True)),
                ('fixed_at', models.DateTimeField(default=django.utils.timezone.now, editable=False, verbose_name='limits and rule fixed at')),
            ],
            options={
                'verbose_name': 'tolerance',
                'verbose_name_plural': 'tolerances',
                'db_table': 'certificates_tolerance',
                'ordering': ['device_model', 'profile', 'name'],
            },
        ),
        migrations.CreateModel(
            name='Certificate',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('state', models.CharField(choices=[('draft', 'prepared, awaiting review'), ('issued', 'issued'), ('revoked', 'revoked'), ('discarded', 'discarded draft')], db_index=True, default='draft', max_length=10)),
                ('number', models.CharField(blank=True, max_length=20, null=True, unique=True)),
                ('year', models.PositiveIntegerField(blank=True, null=True)),
                ('seq', models.PositiveIntegerField(blank=True, null=True)),
                ('verdict', models.CharField(blank=True, choices=[('pass', 'Pass'), ('conditional_pass', 'Conditional pass'), ('conditional_fail', 'Conditional fail'), ('fail', 'Fail')], db_index=True, max_length=20)),
                ('decision', models.JSONField(blank=True, default=dict)),
                ('figures', models.JSONField(blank=True, default=dict)),
                ('remarks', models.TextField(blank=True)),
                ('prepared_at', models.DateTimeField(auto_now_add=True)),
                ('signed_name', models.CharField(blank=True, max_length=200)),
                ('signed_at', models.DateTimeField(blank=True, null=True)),
                ('signature_meaning', models.CharField(blank=True, max_length=40)),
                ('record_sha256', models.CharField(blank=True, max_length=64)),
                ('signature_hash', models.CharField(blank=True, max_length=64)),
                ('signing_cert_sha256', models.CharField(blank=True, max_length=64)),
                ('issued_at', models.DateTimeField(blank=True, null=True)),
                ('pdf', models.FileField(blank=True, max_length=300, upload_to='certificates/%Y/')),
                ('pdf_sha256', models.CharField(blank=True, db_index=True, max_length=64)),
                ('content_mac', models.CharField(blank=True, default='', max_length=64)),
                ('state_mac', models.CharField(blank=True, default='', max_length=64)),
                ('revoked_at', models.DateTimeField(blank=True, null=True)),
                ('revoke_reason', models.TextField(blank=True)),
                ('prepared_by', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL)),
                ('revoked_by', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL)),
            ],
            options={
                'verbose_name': 'certificate',
                'verbose_name_plural': 'certificates',
                'db_table': 'certificates_certificate',
                'ordering': ['-issued_at', '-prepared_at'],
            },
        ),
        migrations.AddField(
            model_name='certificate',
            name='run',
            field=models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='certificates', to='testing.benchrun'),
        ),
        migrations.AddField(
            model_name='certificate',
            name='signed_by',
            field=models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL),
        ),
        migrations.AddField(
            model_name='certificate',
            name='supersedes',
            field=models.OneToOneField(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='superseded_by', to='certification.certificate'),
        ),
        migrations.AddField(
            model_name='impactreview',
            name='certificate',
            field=models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='impact_reviews', to='certification.certificate'),
        ),
        migrations.AddField(
            model_name='impactreview',
            name='reviewer',
            field=models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL),
        ),
        migrations.AddField(
            model_name='impactreview',
            name='standard',
            field=models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='impact_reviews', to='lab.referencestandard'),
        ),
        migrations.AddField(
            model_name='tolerance',
            name='device_model',
            field=models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='tolerances', to='registry.devicemodel', verbose_name='device model'),
        ),
        migrations.AddField(
            model_name='tolerance',
            name='profile',
            field=models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='tolerances', to='lab.seastateprofile', verbose_name='profile'),
        ),
        migrations.AddField(
            model_name='certificate',
            name='tolerance',
            field=models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='certificates', to='certification.tolerance'),
        ),
        migrations.AddConstraint(
            model_name='impactreview',
            constraint=models.UniqueConstraint(fields=('standard', 'certificate', 'out_of_tolerance_since'), name='uniq_impact_review'),
        ),
        migrations.AddIndex(
            model_name='tolerance',
            index=models.Index(fields=['device_model', 'profile'], name='certificate_device__156649_idx'),
        ),
        migrations.AddIndex(
            model_name='certificate',
            index=models.Index(fields=['run', 'state'], name='certificate_run_id_b7a145_idx'),
        ),
        migrations.AddConstraint(
            model_name='certificate',
            constraint=models.UniqueConstraint(fields=('year', 'seq'), name='uniq_cert_year_seq'),
        ),
        migrations.AddConstraint(
            model_name='certificate',
            constraint=models.UniqueConstraint(condition=models.Q(('state', 'issued')), fields=('run',), name='uniq_issued_cert_per_run'),
        ),
        migrations.AddConstraint(
            model_name='certificate',
            constraint=models.CheckConstraint(condition=models.Q(('state__in', ['draft', 'discarded']), models.Q(('number__isnull', False), ('seq__isnull', False), ('signed_at__isnull', False), models.Q(('pdf_sha256', ''), _negated=True), models.Q(('signature_hash', ''), _negated=True)), _connector='OR'), name='cert_issued_is_complete'),
        ),
        migrations.AddConstraint(
            model_name='certificate',
            constraint=models.CheckConstraint(condition=models.Q(models.Q(('state', 'revoked'), _negated=True), models.Q(('revoked_at__isnull', False), models.Q(('revoke_reason', ''), _negated=True)), _connector='OR'), name='cert_revoked_has_reason'),
        ),
        migrations.RunPython(install_guards, remove_guards),
    ]
