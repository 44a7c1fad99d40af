"""The lab context's tables, as the former apps ``benches``, ``seastates``, ``standards`` left them.

Every table keeps its name (``Meta.db_table``), so a database migrated before the
contexts (docs/CHANGELOG.md) has nothing to do: all the migrations this one ``replaces``
are recorded there, so Django records this one as applied without running it, and
``lab`` 0002 renames the content types. A new database is created from here.
"""

import django.db.models.deletion
import dynerr_web.lab.standards.models
from django.conf import settings
from django.db import migrations, models


class Migration(migrations.Migration):

    initial = True

    replaces = [
        ("benches", "0001_initial"),
        ("benches", "0002_bench_reference_data"),
        ("seastates", "0001_initial"),
        ("standards", "0001_initial"),
        ("standards", "0002_benches_reference_sensors"),
        ("standards", "0003_reminder_sent"),
    ]

    dependencies = [
        migrations.swappable_dependency(settings.AUTH_USER_MODEL),
    ]

    operations = [
        migrations.CreateModel(
            name='Bench',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('code', models.SlugField(unique=True)),
                ('name', models.CharField(max_length=120, verbose_name='name')),
                ('axis', models.CharField(choices=[('roll', 'roll'), ('pitch', 'pitch'), ('yaw', 'yaw')], max_length=10, verbose_name='axis')),
                ('max_angle_deg', models.FloatField(verbose_name='max angle, °')),
                ('max_rate_dps', models.FloatField(verbose_name='max rate, °/s')),
                ('max_accel_dps2', models.FloatField(verbose_name='max acceleration, °/s²')),
                ('f_min_hz', models.FloatField(verbose_name='lowest frequency, Hz')),
                ('f_max_hz', models.FloatField(verbose_name='highest frequency, Hz')),
                ('reference_sensor', models.CharField(max_length=200, verbose_name='reference sensor')),
                ('calibration_certificate', models.CharField(blank=True, max_length=100, verbose_name='calibration certificate')),
                ('calibrated_on', models.DateField(blank=True, null=True, verbose_name='calibrated on')),
                ('calibration_due', models.DateField(verbose_name='calibration due')),
                ('ref_uncertainty_deg', models.FloatField(blank=True, help_text='Uncertainty of one reading of the reference sensor, as stated on its calibration certificate (expanded, with the coverage factor below).', null=True, verbose_name='reference uncertainty, °')),
                ('ref_uncertainty_k', models.FloatField(default=2.0, help_text='k of the stated uncertainty; 1 if it is a standard uncertainty.', verbose_name='coverage factor of the reference uncertainty')),
                ('ref_scale_error', models.FloatField(blank=True, help_text="Half-width of the reference's scale error, e.g. 0.002 for ±0.2 % (rectangular distribution).", null=True, verbose_name='reference scale error limit (relative)')),
                ('timing_uncertainty_s', models.FloatField(blank=True, help_text="Half-width of the time offset between the reference's and the device's time stamps after alignment (rectangular distribution).", null=True, verbose_name='synchronisation uncertainty limit, s')),
            ],
            options={
                'verbose_name': 'bench',
                'verbose_name_plural': 'benches',
                'db_table': 'benches_bench',
                'ordering': ['code'],
            },
        ),
        migrations.CreateModel(
            name='ReferenceStandard',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('code', models.SlugField(max_length=60, unique=True, verbose_name='code')),
                ('name', models.CharField(max_length=200, verbose_name='name')),
                ('manufacturer', models.CharField(blank=True, max_length=120, verbose_name='manufacturer')),
                ('model_name', models.CharField(blank=True, max_length=120, verbose_name='model')),
                ('serial', models.CharField(blank=True, max_length=100, verbose_name='serial number')),
                ('kind', models.CharField(choices=[('bench_reference', 'bench reference sensor'), ('instrument', 'other measuring instrument')], default='bench_reference', max_length=20, verbose_name='kind')),
                ('active', models.BooleanField(default=True, verbose_name='in use')),
                ('out_of_tolerance_since', models.DateField(blank=True, null=True, verbose_name='out of tolerance since')),
                ('out_of_tolerance_reason', models.TextField(blank=True, verbose_name='why out of tolerance')),
                ('out_of_tolerance_marked_at', models.DateTimeField(blank=True, null=True)),
                ('created_at', models.DateTimeField(auto_now_add=True)),
                ('bench', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='standards', to='lab.bench', verbose_name='bench')),
                ('out_of_tolerance_marked_by', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL)),
            ],
            options={
                'verbose_name': 'reference standard',
                'verbose_name_plural': 'reference standards',
                'db_table': 'standards_referencestandard',
                'ordering': ['code'],
            },
        ),
        migrations.CreateModel(
            name='ReminderSent',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('kind', models.CharField(choices=[('bench', 'bench'), ('standard', 'reference standard')], max_length=10)),
                ('object_pk', models.PositiveIntegerField()),
                ('label', models.CharField(max_length=200)),
                ('due_on', models.DateField()),
                ('lead_days', models.PositiveIntegerField()),
                ('sent_on', models.DateField()),
                ('sent_at', models.DateTimeField(auto_now_add=True)),
                ('recipients', models.TextField()),
            ],
            options={
                'verbose_name': 'reminder sent',
                'verbose_name_plural': 'reminders sent',
                'db_table': 'standards_remindersent',
                'ordering': ['-sent_at'],
                'constraints': [models.UniqueConstraint(fields=('kind', 'object_pk', 'due_on', 'lead_days'), name='uniq_reminder_stage'), models.UniqueConstraint(fields=('kind', 'object_pk', 'sent_on'), name='uniq_reminder_day')],
            },
        ),
        migrations.CreateModel(
            name='SeaStateProfile',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('family', models.SlugField(help_text='Versions of one profile share a family.', max_length=80, verbose_name='profile family')),
                ('version', models.PositiveIntegerField(default=1, verbose_name='version')),
                ('name', models.CharField(max_length=160, verbose_name='name')),
                ('axis', models.CharField(choices=[('roll', 'roll'), ('pitch', 'pitch'), ('yaw', 'yaw')], max_length=10, verbose_name='axis')),
                ('vessel', models.CharField(blank=True, max_length=160, verbose_name='vessel')),
                ('displacement_t', models.FloatField(blank=True, null=True, verbose_name='displacement, t')),
                ('source', models.CharField(choices=[('sea_trial', 'sea-trial record'), ('parametric', 'parametric model'), ('table', 'table')], max_length=20, verbose_name='source')),
                ('params', models.JSONField(blank=True, default=dict, verbose_name='parameters')),
                ('spectrum', models.JSONField(verbose_name='spectrum')),
                ('band_lo_hz', models.FloatField(verbose_name='band from, Hz')),
                ('band_hi_hz', models.FloatField(verbose_name='band to, Hz')),
                ('sigma_deg', models.FloatField(verbose_name='σ of the motion, °')),
                ('peak_hz', models.FloatField(blank=True, null=True, verbose_name='peak frequency, Hz')),
                ('created_at', models.DateTimeField(auto_now_add=True)),
                ('created_by', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL)),
                ('supersedes', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='superseded_by', to='lab.seastateprofile')),
            ],
            options={
                'verbose_name': 'sea-state profile',
                'verbose_name_plural': 'sea-state profiles',
                'db_table': 'seastates_seastateprofile',
                'ordering': ['family', '-version'],
            },
        ),
        migrations.CreateModel(
            name='BenchProgram',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('code', models.SlugField(max_length=80, unique=True, verbose_name='program')),
                ('seed', models.BigIntegerField(verbose_name='seed')),
                ('duration_s', models.FloatField(verbose_name='duration, s')),
                ('n_components', models.PositiveIntegerField(verbose_name='components')),
                ('scale', models.FloatField(default=1.0, verbose_name='amplitude scale')),
                ('program', models.JSONField(verbose_name='program')),
                ('limits', models.JSONField(verbose_name='bench limits')),
                ('alarm_db', models.FloatField(default=3.0, verbose_name='alarm band, ±dB')),
                ('abort_db', models.FloatField(default=6.0, verbose_name='abort band, ±dB')),
                ('sigma_deg', models.FloatField(verbose_name='σ of the motion, °')),
                ('notes', models.TextField(blank=True, verbose_name='notes')),
                ('created_at', models.DateTimeField(auto_now_add=True)),
                ('bench', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='programs', to='lab.bench', verbose_name='bench')),
                ('created_by', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL)),
                ('profile', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='programs', to='lab.seastateprofile', verbose_name='profile')),
            ],
            options={
                'verbose_name': 'bench program',
                'verbose_name_plural': 'bench programs',
                'db_table': 'seastates_benchprogram',
                'ordering': ['-created_at'],
            },
        ),
        migrations.CreateModel(
            name='StandardCalibration',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('certificate_number', models.CharField(blank=True, max_length=100, verbose_name='certificate number')),
                ('issuer', models.CharField(blank=True, max_length=200, verbose_name='issued by')),
                ('calibrated_on', models.DateField(blank=True, null=True, verbose_name='calibrated on')),
                ('due_on', models.DateField(verbose_name='calibration due')),
                ('uncertainty_deg', models.FloatField(blank=True, null=True, verbose_name='expanded uncertainty, °')),
                ('uncertainty_k', models.FloatField(default=2.0, verbose_name='coverage factor k')),
                ('file', models.FileField(blank=True, max_length=300, upload_to=dynerr_web.lab.standards.models.calibration_file_path)),
                ('file_name', models.CharField(blank=True, max_length=255)),
                ('file_size', models.BigIntegerField(blank=True, null=True)),
                ('file_sha256', models.CharField(blank=True, db_index=True, max_length=64)),
                ('recorded_at', models.DateTimeField(auto_now_add=True)),
                ('recorded_by', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL)),
                ('standard', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='calibrations', to='lab.referencestandard', verbose_name='standard')),
            ],
            options={
                'verbose_name': 'calibration certificate',
                'verbose_name_plural': 'calibration certificates',
                'db_table': 'standards_standardcalibration',
                'ordering': ['standard', '-due_on'],
            },
        ),
        migrations.AddConstraint(
            model_name='seastateprofile',
            constraint=models.UniqueConstraint(fields=('family', 'version'), name='uniq_profile_version'),
        ),
    ]
