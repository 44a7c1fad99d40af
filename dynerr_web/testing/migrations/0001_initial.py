"""The testing context's tables, as the former apps ``benchruns``, ``references`` left them.

Every table keeps its name (``Meta.db_table``), so a database migrated before the
contexts (docs/CHANGELOG.md) has nothing to do: all the migrations this one ``replaces``
are recorded there, so Django records this one as applied without running it, and
``testing`` 0002 renames the content types. A new database is created from here.
"""

import django.core.validators
import django.db.models.deletion
import django.utils.timezone
from django.conf import settings
from django.db import migrations, models


def install_guards(apps, schema_editor):
    """The append-only triggers on raw files and analysis results (formerly benchruns 0002)."""
    from dynerr_web.testing.benchruns.dbguard import install_guard

    install_guard(
        schema_editor.connection,
        raw_model=apps.get_model("rawfiles", "RawFile"),
        result_model=apps.get_model("testing", "AnalysisResult"),
    )


def remove_guards(apps, schema_editor):
    from dynerr_web.testing.benchruns.dbguard import unguard_sql

    with schema_editor.connection.cursor() as cur:
        for sql in unguard_sql(schema_editor.connection.vendor):
            cur.execute(sql)


class Migration(migrations.Migration):

    initial = True

    replaces = [
        ("benchruns", "0001_initial"),
        ("benchruns", "0002_rawfile_result_append_only"),
        ("benchruns", "0003_heartbeat_shared_log_justification"),
        ("benchruns", "0004_environment"),
        ("benchruns", "0005_job_fields_verbose_names"),
        ("benchruns", "0006_rawfile_moved_to_rawfiles_app"),
        ("benchruns", "0007_run_raw_file_links"),
        ("benchruns", "0008_content_macs"),
        ("references", "0001_initial"),
        ("references", "0002_seatrialreference_heartbeat_at"),
        ("references", "0003_job_fields_verbose_names"),
        ("references", "0004_raw_files_to_rawfiles_app"),
        ("references", "0005_sea_trial_raw_file_links"),
    ]

    dependencies = [
        ('core', '0003_auditentry_append_only'),
        ('lab', '0001_initial'),
        ('rawfiles', '0002_rawfile_content_mac'),
        ('registry', '0001_initial'),
        migrations.swappable_dependency(settings.AUTH_USER_MODEL),
    ]

    operations = [
        migrations.CreateModel(
            name='BenchRun',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('error', models.TextField(blank=True, verbose_name='error')),
                ('attempts', models.PositiveIntegerField(default=0)),
                ('started_at', models.DateTimeField(blank=True, null=True)),
                ('heartbeat_at', models.DateTimeField(blank=True, null=True)),
                ('finished_at', models.DateTimeField(blank=True, null=True)),
                ('method', models.CharField(choices=[('spectral', 'spectral (polyharmonic)'), ('deterministic', 'deterministic (harmonic)')], default='spectral', max_length=20, verbose_name='method')),
                ('heading', models.BooleanField(default=False, verbose_name='heading (wraps at 360°)')),
                ('tested_at', models.DateTimeField(db_index=True, verbose_name='tested at')),
                ('params', models.JSONField(blank=True, default=dict, verbose_name='analysis parameters')),
                ('status', models.CharField(choices=[('queued', 'queued'), ('running', 'running'), ('done', 'done'), ('failed', 'failed')], db_index=True, default='queued', max_length=10, verbose_name='status')),
                ('queued_at', models.DateTimeField(blank=True, null=True)),
                ('bench_in_calibration', models.BooleanField(null=True, verbose_name='bench in calibration')),
                ('motion_valid', models.BooleanField(null=True, verbose_name='bench motion within tolerance')),
                ('ambient_temperature_c', models.FloatField(blank=True, null=True, validators=[django.core.validators.MinValueValidator(-80.0), django.core.validators.MaxValueValidator(100.0)], verbose_name='ambient temperature, °C')),
                ('relative_humidity_pct', models.FloatField(blank=True, null=True, validators=[django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(100.0)], verbose_name='relative humidity, %')),
                ('supply_voltage_v', models.FloatField(blank=True, null=True, validators=[django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(1000.0)], verbose_name='supply voltage, V')),
                ('environment_log', models.JSONField(blank=True, default=dict)),
                ('sigma_deg', models.FloatField(blank=True, db_index=True, null=True)),
                ('mean_deg', models.FloatField(blank=True, null=True)),
                ('created_at', models.DateTimeField(auto_now_add=True)),
                ('bench', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='bench_runs', to='lab.bench', verbose_name='bench')),
                ('device', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='bench_runs', to='registry.device', verbose_name='device')),
                ('operator', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='bench_runs', to=settings.AUTH_USER_MODEL, verbose_name='operator')),
                ('profile', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='bench_runs', to='lab.seastateprofile', verbose_name='profile')),
                ('program', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='bench_runs', to='lab.benchprogram', verbose_name='program')),
            ],
            options={
                'verbose_name': 'bench run',
                'verbose_name_plural': 'bench runs',
                'db_table': 'benchruns_benchrun',
                'ordering': ['-tested_at'],
            },
        ),
        migrations.CreateModel(
            name='AnalysisResult',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('analysis_version', models.CharField(max_length=40)),
                ('params', models.JSONField(default=dict)),
                ('sigma_deg', models.FloatField()),
                ('mean_deg', models.FloatField()),
                ('rms_deg', models.FloatField()),
                ('sigma_time_deg', models.FloatField()),
                ('sigma_ci_low_deg', models.FloatField()),
                ('sigma_ci_high_deg', models.FloatField()),
                ('dof', models.FloatField()),
                ('n', models.PositiveIntegerField()),
                ('fs_hz', models.FloatField()),
                ('duration_s', models.FloatField()),
                ('summary', models.JSONField()),
                ('curves', models.JSONField(default=dict)),
                ('motion_check', models.JSONField(blank=True, null=True)),
                ('content_sha256', models.CharField(max_length=64)),
                ('content_mac', models.CharField(blank=True, default='', max_length=64)),
                ('created_at', models.DateTimeField(auto_now_add=True)),
                ('run', models.OneToOneField(on_delete=django.db.models.deletion.PROTECT, related_name='result', to='testing.benchrun')),
            ],
            options={
                'verbose_name': 'analysis result',
                'verbose_name_plural': 'analysis results',
                'db_table': 'benchruns_analysisresult',
            },
        ),
        migrations.CreateModel(
            name='BenchRunRawFile',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('role', models.CharField(blank=True, choices=[('log', 'log (reference and device)'), ('device_log', 'device log'), ('bench_log', 'bench log'), ('reference_log', 'reference instrument log'), ('harmonic_log', 'harmonic run log')], default='', max_length=20)),
                ('original_name', models.CharField(blank=True, default='', max_length=255)),
                ('uploaded_at', models.DateTimeField(default=django.utils.timezone.now)),
                ('raw_file', models.ForeignKey(db_column='rawfile_id', on_delete=django.db.models.deletion.CASCADE, related_name='bench_run_links', to='rawfiles.rawfile')),
                ('run', models.ForeignKey(db_column='benchrun_id', on_delete=django.db.models.deletion.CASCADE, related_name='file_links', to='testing.benchrun')),
                ('uploaded_by', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL)),
            ],
            options={
                'verbose_name': 'raw file of a run',
                'verbose_name_plural': 'raw files of runs',
                'db_table': 'benchruns_benchrun_raw_files',
                'ordering': ['pk'],
                'unique_together': {('run', 'raw_file')},
            },
        ),
        migrations.AddField(
            model_name='benchrun',
            name='raw_files',
            field=models.ManyToManyField(blank=True, related_name='bench_runs', through='testing.BenchRunRawFile', to='rawfiles.rawfile'),
        ),
        migrations.CreateModel(
            name='DeterministicSeries',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('status', models.CharField(choices=[('queued', 'queued'), ('running', 'running'), ('done', 'done'), ('failed', 'failed')], default='queued', max_length=10, verbose_name='status')),
                ('error', models.TextField(blank=True, verbose_name='error')),
                ('attempts', models.PositiveIntegerField(default=0)),
                ('started_at', models.DateTimeField(blank=True, null=True)),
                ('heartbeat_at', models.DateTimeField(blank=True, null=True)),
                ('finished_at', models.DateTimeField(blank=True, null=True)),
                ('tested_at', models.DateTimeField(verbose_name='tested at')),
                ('heading', models.BooleanField(default=False)),
                ('analysis_version', models.CharField(blank=True, max_length=40)),
                ('table', models.JSONField(blank=True, null=True)),
                ('created_at', models.DateTimeField(auto_now_add=True)),
                ('bench', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='deterministic_series', to='lab.bench', verbose_name='bench')),
                ('device', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='deterministic_series', to='registry.device', verbose_name='device')),
                ('operator', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='deterministic_series', to=settings.AUTH_USER_MODEL)),
            ],
            options={
                'verbose_name': 'deterministic series',
                'verbose_name_plural': 'deterministic series',
                'db_table': 'benchruns_deterministicseries',
                'ordering': ['-tested_at'],
            },
        ),
        migrations.CreateModel(
            name='HarmonicRun',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('amplitude_deg', models.FloatField(verbose_name='amplitude, °')),
                ('period_s', models.FloatField(verbose_name='period, s')),
                ('file_name', models.CharField(blank=True, default='', max_length=255)),
                ('rms_error_deg', models.FloatField(blank=True, null=True)),
                ('gain', models.FloatField(blank=True, null=True)),
                ('phase_lag_deg', models.FloatField(blank=True, null=True)),
                ('raw_file', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='harmonic_runs', to='rawfiles.rawfile')),
                ('series', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='runs', to='testing.deterministicseries')),
            ],
            options={
                'db_table': 'benchruns_harmonicrun',
                'ordering': ['amplitude_deg', 'period_s'],
            },
        ),
        migrations.CreateModel(
            name='RunReference',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('in_calibration', models.BooleanField()),
                ('frozen_at', models.DateTimeField(auto_now_add=True)),
                ('calibration', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='run_links', to='lab.standardcalibration')),
                ('run', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='reference_links', to='testing.benchrun')),
                ('standard', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='run_links', to='lab.referencestandard')),
            ],
            options={
                'db_table': 'standards_runreference',
                'ordering': ['run', 'standard'],
            },
        ),
        migrations.CreateModel(
            name='SeaTrialRawFile',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('role', models.CharField(blank=True, choices=[('log', 'log (reference and device)'), ('device_log', 'device log'), ('bench_log', 'bench log'), ('reference_log', 'reference instrument log'), ('harmonic_log', 'harmonic run log')], default='', max_length=20)),
                ('original_name', models.CharField(blank=True, default='', max_length=255)),
                ('uploaded_at', models.DateTimeField(default=django.utils.timezone.now)),
                ('raw_file', models.ForeignKey(db_column='rawfile_id', on_delete=django.db.models.deletion.CASCADE, related_name='sea_trial_links', to='rawfiles.rawfile')),
                ('uploaded_by', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL)),
            ],
            options={
                'verbose_name': 'raw file of a sea trial',
                'verbose_name_plural': 'raw files of sea trials',
                'db_table': 'references_seatrialreference_raw_files',
                'ordering': ['pk'],
            },
        ),
        migrations.CreateModel(
            name='SeaTrialReference',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('status', models.CharField(choices=[('queued', 'queued'), ('running', 'running'), ('done', 'done'), ('failed', 'failed')], default='queued', max_length=10, verbose_name='status')),
                ('error', models.TextField(blank=True, verbose_name='error')),
                ('attempts', models.PositiveIntegerField(default=0)),
                ('started_at', models.DateTimeField(blank=True, null=True)),
                ('heartbeat_at', models.DateTimeField(blank=True, null=True)),
                ('finished_at', models.DateTimeField(blank=True, null=True)),
                ('name', models.CharField(max_length=160, verbose_name='name')),
                ('vessel', models.CharField(max_length=160, verbose_name='vessel')),
                ('displacement_t', models.FloatField(blank=True, null=True, verbose_name='displacement, t')),
                ('axis', models.CharField(choices=[('roll', 'roll'), ('pitch', 'pitch'), ('yaw', 'yaw')], max_length=10, verbose_name='axis')),
                ('heading', models.BooleanField(default=False)),
                ('reference_instrument', models.CharField(max_length=200, verbose_name='reference instrument')),
                ('trial_date', models.DateField(verbose_name='trial date')),
                ('params', models.JSONField(blank=True, default=dict)),
                ('analysis_version', models.CharField(blank=True, max_length=40)),
                ('sigma_deg', models.FloatField(blank=True, null=True)),
                ('mean_deg', models.FloatField(blank=True, null=True)),
                ('summary', models.JSONField(blank=True, null=True)),
                ('curves', models.JSONField(blank=True, null=True)),
                ('created_at', models.DateTimeField(auto_now_add=True)),
                ('created_by', models.ForeignKey(null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL)),
                ('derived_profile', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='derived_from_trials', to='lab.seastateprofile')),
                ('device', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='sea_trials', to='registry.device', verbose_name='device')),
                ('device_model', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='sea_trials', to='registry.devicemodel', verbose_name='device model')),
                ('profile', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='sea_trials', to='lab.seastateprofile', verbose_name='profile')),
                ('raw_files', models.ManyToManyField(blank=True, related_name='sea_trials', through='testing.SeaTrialRawFile', to='rawfiles.rawfile')),
            ],
            options={
                'verbose_name': 'sea-trial reference',
                'verbose_name_plural': 'sea-trial references',
                'db_table': 'references_seatrialreference',
                'ordering': ['-trial_date'],
            },
        ),
        migrations.AddField(
            model_name='seatrialrawfile',
            name='trial',
            field=models.ForeignKey(db_column='seatrialreference_id', on_delete=django.db.models.deletion.CASCADE, related_name='file_links', to='testing.seatrialreference'),
        ),
        migrations.CreateModel(
            name='SharedLogJustification',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('other_run_ids', models.JSONField(default=list)),
                ('reason', models.TextField(verbose_name='reason')),
                ('recorded_at', models.DateTimeField(auto_now_add=True)),
                ('recorded_by', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL)),
                ('run', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='shared_log_justifications', to='testing.benchrun')),
            ],
            options={
                'verbose_name': 'shared-log justification',
                'verbose_name_plural': 'shared-log justifications',
                'db_table': 'benchruns_sharedlogjustification',
                'ordering': ['-recorded_at', '-pk'],
            },
        ),
        migrations.AddIndex(
            model_name='benchrun',
            index=models.Index(fields=['device', '-tested_at'], name='benchruns_b_device__434a0c_idx'),
        ),
        migrations.AddIndex(
            model_name='benchrun',
            index=models.Index(fields=['bench', 'tested_at'], name='benchruns_b_bench_i_135533_idx'),
        ),
        migrations.AddIndex(
            model_name='benchrun',
            index=models.Index(fields=['operator', 'tested_at'], name='benchruns_b_operato_e0d64b_idx'),
        ),
        migrations.AddIndex(
            model_name='benchrun',
            index=models.Index(fields=['status', 'started_at'], name='benchruns_b_status_f4967e_idx'),
        ),
        migrations.AddConstraint(
            model_name='harmonicrun',
            constraint=models.UniqueConstraint(fields=('series', 'amplitude_deg', 'period_s'), name='uniq_harmonic_cell'),
        ),
        migrations.AddIndex(
            model_name='runreference',
            index=models.Index(fields=['standard', 'run'], name='standards_r_standar_4da243_idx'),
        ),
        migrations.AddConstraint(
            model_name='runreference',
            constraint=models.UniqueConstraint(fields=('run', 'standard'), name='uniq_run_reference'),
        ),
        migrations.AlterUniqueTogether(
            name='seatrialrawfile',
            unique_together={('trial', 'raw_file')},
        ),
        migrations.RunPython(install_guards, remove_guards),
    ]
