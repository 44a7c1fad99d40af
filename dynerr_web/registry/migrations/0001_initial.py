"""The registry context's tables, as the former app ``devices`` left them.

Every table keeps its name (``Meta.db_table``), so a database migrated before the
contexts (docs/CHANGELOG.md) has nothing to do: all the migrations this one ``replaces``
are recorded there, so Django records this one as applied without running it, and
``registry`` 0002 renames the content types. A new database is created from here.
"""

import django.db.models.deletion
from django.db import migrations, models


class Migration(migrations.Migration):

    initial = True

    replaces = [
        ("devices", "0001_initial"),
        ("devices", "0002_devicemodel_resolution_deg"),
        ("devices", "0003_environment"),
        ("devices", "0004_customers"),
        ("devices", "0005_control_rules"),
    ]

    dependencies = [
    ]

    operations = [
        migrations.CreateModel(
            name='Customer',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('name', models.CharField(max_length=200, unique=True, verbose_name='name')),
                ('address', models.TextField(blank=True, verbose_name='address')),
                ('contact_name', models.CharField(blank=True, max_length=120, verbose_name='contact person')),
                ('contact_email', models.EmailField(blank=True, max_length=254, verbose_name='contact e-mail')),
                ('contact_phone', models.CharField(blank=True, max_length=40, verbose_name='contact telephone')),
                ('notes', models.TextField(blank=True, verbose_name='notes')),
                ('active', models.BooleanField(default=True, verbose_name='active')),
                ('created_at', models.DateTimeField(auto_now_add=True)),
            ],
            options={
                'verbose_name': 'customer',
                'verbose_name_plural': 'customers',
                'db_table': 'devices_customer',
                'ordering': ['name'],
            },
        ),
        migrations.CreateModel(
            name='DeviceType',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('code', models.SlugField(unique=True)),
                ('name', models.CharField(max_length=120, verbose_name='name')),
                ('kind', models.CharField(choices=[('inclinometer', 'electronic inclinometer'), ('magnetic_compass', 'magnetic compass'), ('gyrocompass', 'gyrocompass'), ('attitude_sensor', 'attitude and heading sensor'), ('other', 'other')], max_length=30, verbose_name='kind')),
                ('quantity', models.CharField(choices=[('roll', 'roll'), ('pitch', 'pitch'), ('heading', 'heading')], max_length=10, verbose_name='measured quantity')),
                ('unit', models.CharField(default='deg', max_length=10, verbose_name='unit')),
            ],
            options={
                'verbose_name': 'device type',
                'verbose_name_plural': 'device types',
                'db_table': 'devices_devicetype',
                'ordering': ['name'],
            },
        ),
        migrations.CreateModel(
            name='DeviceModel',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('manufacturer', models.CharField(max_length=120, verbose_name='manufacturer')),
                ('name', models.CharField(max_length=120, verbose_name='model')),
                ('description', models.TextField(blank=True, verbose_name='description')),
                ('resolution_deg', models.FloatField(blank=True, help_text="Quantisation step of the device's output (for the uncertainty budget); empty when finer than its log's digits.", null=True, verbose_name='resolution, °')),
                ('env_temperature_min_c', models.FloatField(blank=True, null=True, verbose_name='lowest ambient temperature, °C')),
                ('env_temperature_max_c', models.FloatField(blank=True, null=True, verbose_name='highest ambient temperature, °C')),
                ('env_humidity_max_pct', models.FloatField(blank=True, null=True, verbose_name='highest relative humidity, %')),
                ('env_supply_min_v', models.FloatField(blank=True, null=True, verbose_name='lowest supply voltage, V')),
                ('env_supply_max_v', models.FloatField(blank=True, null=True, verbose_name='highest supply voltage, V')),
                ('retest_interval_months', models.PositiveSmallIntegerField(blank=True, null=True, verbose_name='retest interval, months')),
                ('control_rules', models.CharField(choices=[('western_electric', 'Western Electric rules 1–4'), ('nelson', 'Nelson rules 1–8'), ('none', 'limits only, no run rules')], default='western_electric', max_length=20, verbose_name='control-chart run rules')),
                ('device_type', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='models', to='registry.devicetype', verbose_name='device type')),
            ],
            options={
                'verbose_name': 'device model',
                'verbose_name_plural': 'device models',
                'db_table': 'devices_devicemodel',
                'ordering': ['manufacturer', 'name'],
            },
        ),
        migrations.CreateModel(
            name='ProductionBatch',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('code', models.CharField(max_length=60, unique=True, verbose_name='batch')),
                ('produced_on', models.DateField(blank=True, null=True, verbose_name='produced on')),
                ('notes', models.TextField(blank=True, verbose_name='notes')),
                ('order_reference', models.CharField(blank=True, max_length=80, verbose_name='order / reference number')),
                ('customer', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='batches', to='registry.customer', verbose_name='customer')),
                ('device_model', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='batches', to='registry.devicemodel', verbose_name='device model')),
            ],
            options={
                'verbose_name': 'production batch',
                'verbose_name_plural': 'production batches',
                'db_table': 'devices_productionbatch',
                'ordering': ['-produced_on', 'code'],
            },
        ),
        migrations.CreateModel(
            name='Device',
            fields=[
                ('id', models.BigAutoField(auto_created=True, primary_key=True, serialize=False, verbose_name='ID')),
                ('serial', models.CharField(max_length=60, verbose_name='serial number')),
                ('firmware', models.CharField(blank=True, max_length=60, verbose_name='firmware')),
                ('received_on', models.DateField(blank=True, null=True, verbose_name='received on')),
                ('order_reference', models.CharField(blank=True, max_length=80, verbose_name='order / reference number')),
                ('customer', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='devices', to='registry.customer', verbose_name='customer')),
                ('device_model', models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='devices', to='registry.devicemodel', verbose_name='device model')),
                ('batch', models.ForeignKey(blank=True, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='devices', to='registry.productionbatch', verbose_name='batch')),
            ],
            options={
                'verbose_name': 'device',
                'verbose_name_plural': 'devices',
                'db_table': 'devices_device',
                'ordering': ['device_model', 'serial'],
            },
        ),
        migrations.AddConstraint(
            model_name='devicemodel',
            constraint=models.UniqueConstraint(fields=('manufacturer', 'name'), name='uniq_device_model'),
        ),
        migrations.AddIndex(
            model_name='device',
            index=models.Index(fields=['serial'], name='devices_dev_serial_31b10e_idx'),
        ),
        migrations.AddConstraint(
            model_name='device',
            constraint=models.UniqueConstraint(fields=('device_model', 'serial'), name='uniq_serial_per_model'),
        ),
    ]
