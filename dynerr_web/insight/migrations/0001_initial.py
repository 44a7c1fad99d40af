"""The insight context's tables, as the former apps ``stats``, ``notifications`` left them.

Every table keeps its name (``Meta.db_table``), so a database migrated before the
contexts (docs/CHANGELOG.md) has nothing to do: all the migrations this one ``replaces``
are recorded there, so Django records this one as applied without running it, and
``insight`` 0002 renames the content types. A new database is created from here.
"""

import django.db.models.deletion
from django.conf import settings
from django.db import migrations, models


class Migration(migrations.Migration):

    initial = True

    replaces = [
        ("stats", "0001_counting_run"),
        ("stats", "0002_nonconformance"),
        ("stats", "0003_run_tally"),
        ("stats", "0004_counting_run_verdict"),
        ("notifications", "0001_initial"),
    ]

    dependencies = [
        ('lab', '0001_initial'),
        ('registry', '0001_initial'),
        ('testing', '0001_initial'),
        migrations.swappable_dependency(settings.AUTH_USER_MODEL),
    ]

    operations = [
        migrations.CreateModel(
            name='WebhookDelivery',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('event', models.CharField(choices=[('run.done', 'run analysed'), ('run.failed', 'run failed'), ('certificate.draft', 'draft awaiting signature'), ('certificate.issued', 'certificate issued'), ('certificate.revoked', 'certificate revoked')], db_index=True, max_length=40)),
                ('object_type', models.CharField(max_length=40)),
                ('object_pk', models.PositiveIntegerField()),
                ('payload', models.JSONField()),
                ('state', models.CharField(choices=[('pending', 'pending'), ('delivered', 'delivered'), ('failed', 'failed')], db_index=True, default='pending', max_length=10)),
                ('attempts', models.PositiveIntegerField(default=0)),
                ('last_status_code', models.PositiveIntegerField(blank=True, null=True)),
                ('created_at', models.DateTimeField(auto_now_add=True)),
                ('delivered_at', models.DateTimeField(blank=True, null=True)),
            ],
            options={
                'verbose_name': 'webhook delivery',
                'verbose_name_plural': 'webhook deliveries',
                'db_table': 'notifications_webhookdelivery',
                'ordering': ['-created_at', '-pk'],
            },
        ),
        migrations.CreateModel(
            name='NotificationPreference',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('email_events', models.JSONField(default=list)),
                ('user', models.OneToOneField(on_delete=django.db.models.deletion.CASCADE, related_name='notification_preference', to=settings.AUTH_USER_MODEL)),
            ],
            options={
                'db_table': 'notifications_notificationpreference',
            },
        ),
        migrations.CreateModel(
            name='WebhookAttempt',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('at', models.DateTimeField(auto_now_add=True)),
                ('status_code', models.PositiveIntegerField(blank=True, null=True)),
                ('error', models.CharField(blank=True, max_length=500)),
                ('duration_ms', models.PositiveIntegerField(default=0)),
                ('delivery', models.ForeignKey(on_delete=django.db.models.deletion.CASCADE, related_name='attempt_log', to='insight.webhookdelivery')),
            ],
            options={
                'db_table': 'notifications_webhookattempt',
                'ordering': ['at', 'pk'],
            },
        ),
        migrations.CreateModel(
            name='WebhookSubscriber',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('name', models.CharField(max_length=120, verbose_name='name')),
                ('url', models.URLField(max_length=500, verbose_name='URL')),
                ('secret', models.CharField(max_length=128)),
                ('events', models.JSONField(default=list, verbose_name='events')),
                ('active', models.BooleanField(default=True, verbose_name='active')),
                ('created_at', models.DateTimeField(auto_now_add=True)),
                ('created_by', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL)),
            ],
            options={
                'verbose_name': 'webhook subscriber',
                'verbose_name_plural': 'webhook subscribers',
                'db_table': 'notifications_webhooksubscriber',
                'ordering': ['name'],
            },
        ),
        migrations.AddField(
            model_name='webhookdelivery',
            name='subscriber',
            field=models.ForeignKey(on_delete=django.db.models.deletion.CASCADE, related_name='deliveries', to='insight.webhooksubscriber'),
        ),
        migrations.CreateModel(
            name='CountingRun',
            fields=[
                ('run', models.OneToOneField(on_delete=django.db.models.deletion.CASCADE, primary_key=True, related_name='+', serialize=False, to='testing.benchrun')),
                ('tested_at', models.DateTimeField()),
                ('sigma_deg', models.FloatField()),
                ('mean_deg', models.FloatField(null=True)),
                ('certified', models.BooleanField(default=False)),
                ('certificate_verdict', models.CharField(blank=True, max_length=20)),
                ('deciding', models.BooleanField(default=False)),
                ('verdict', models.CharField(default='', max_length=20)),
                ('batch', models.ForeignKey(null=True, on_delete=django.db.models.deletion.CASCADE, related_name='+', to='registry.productionbatch')),
                ('bench', models.ForeignKey(on_delete=django.db.models.deletion.CASCADE, related_name='+', to='lab.bench')),
                ('device', models.ForeignKey(on_delete=django.db.models.deletion.CASCADE, related_name='+', to='registry.device')),
                ('device_model', models.ForeignKey(on_delete=django.db.models.deletion.CASCADE, related_name='+', to='registry.devicemodel')),
                ('operator', models.ForeignKey(on_delete=django.db.models.deletion.CASCADE, related_name='+', to=settings.AUTH_USER_MODEL)),
                ('profile', models.ForeignKey(null=True, on_delete=django.db.models.deletion.CASCADE, related_name='+', to='lab.seastateprofile')),
            ],
            options={
                'db_table': 'stats_countingrun',
                'indexes': [models.Index(fields=['device_model', 'profile'], name='stats_cr_model_profile'), models.Index(fields=['tested_at'], name='stats_cr_tested_at'), models.Index(fields=['device', 'deciding'], name='stats_cr_device_deciding'), models.Index(condition=models.Q(('deciding', True)), fields=['device_model', 'profile', 'batch', 'device', 'run', 'bench', 'tested_at', 'sigma_deg', 'mean_deg', 'certified', 'certificate_verdict', 'verdict'], name='stats_cr_deciding_rows')],
            },
        ),
        migrations.CreateModel(
            name='NonConformance',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('rule', models.CharField(max_length=8, verbose_name='rule')),
                ('points', models.JSONField(default=list, verbose_name='points')),
                ('description', models.TextField(verbose_name='description')),
                ('opened_at', models.DateTimeField(auto_now_add=True, verbose_name='opened at')),
                ('disposition', models.CharField(choices=[('open', 'open'), ('use_as_is', 'use as is'), ('rework', 'rework'), ('scrap', 'scrap'), ('retest', 'retest')], default='open', max_length=12, verbose_name='disposition')),
                ('disposition_at', models.DateTimeField(blank=True, null=True, verbose_name='disposition at')),
                ('disposition_reason', models.TextField(blank=True, verbose_name='reason for the disposition')),
                ('batch', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='nonconformances', to='registry.productionbatch', verbose_name='batch')),
                ('disposition_by', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL, verbose_name='disposition by')),
                ('first_run', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='+', to='testing.benchrun', verbose_name='first signalling run')),
                ('opened_by', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to=settings.AUTH_USER_MODEL, verbose_name='opened by')),
            ],
            options={
                'verbose_name': 'non-conformance',
                'verbose_name_plural': 'non-conformances',
                'db_table': 'stats_nonconformance',
                'ordering': ['-opened_at', '-id'],
                'constraints': [models.UniqueConstraint(fields=('batch', 'rule', 'first_run'), name='uniq_nonconformance_signal')],
            },
        ),
        migrations.CreateModel(
            name='RunTally',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('runs', models.IntegerField(default=0)),
                ('counting', models.IntegerField(default=0)),
                ('excluded', models.IntegerField(default=0)),
                ('in_progress', models.IntegerField(default=0)),
                ('failed_analysis', models.IntegerField(default=0)),
                ('passed', models.IntegerField(default=0)),
                ('failed', models.IntegerField(default=0)),
                ('no_tolerance', models.IntegerField(default=0)),
                ('sigma_sum', models.FloatField(null=True)),
                ('sigma_sq_sum', models.FloatField(null=True)),
                ('sigma_min', models.FloatField(null=True)),
                ('sigma_max', models.FloatField(null=True)),
                ('batch', models.ForeignKey(null=True, on_delete=django.db.models.deletion.CASCADE, related_name='+', to='registry.productionbatch')),
                ('bench', models.ForeignKey(on_delete=django.db.models.deletion.CASCADE, related_name='+', to='lab.bench')),
                ('device_model', models.ForeignKey(on_delete=django.db.models.deletion.CASCADE, related_name='+', to='registry.devicemodel')),
                ('profile', models.ForeignKey(null=True, on_delete=django.db.models.deletion.CASCADE, related_name='+', to='lab.seastateprofile')),
            ],
            options={
                'db_table': 'stats_runtally',
                'indexes': [models.Index(fields=['device_model', 'profile', 'bench'], name='stats_rt_model_profile_bench')],
            },
        ),
    ]
