# The DTC table: every diagnostic trouble code the two nodes set, as SPN / FMI / lamp (SAE J1939-73).
# Read by j1939.dtc.load_dtc_table (common.config: unknown or missing keys and values out of range are
# one-line errors naming this file and the key). Documented in README.md, "J1939 services".
#
#   spn           suspect parameter number: SAE SPNs where one exists, else the proprietary range
#                 516096..524287; per_cylinder: the SPN of cylinder c is spn + c - 1
#   fmi           failure mode identifier: 0 above normal, 1 below normal, 2 erratic, 9 abnormal update
#                 rate, 19 received network data in error, 31 condition exists
#   lamp          the DM1 lamp the DTC lights: amber (warning), red (stop), mil (malfunction), protect
#   hold_s        an event (a rejected frame) keeps the DTC active this long after the last one, s;
#                 0 = active exactly while the condition lasts
#
# sensor: a measured signal of the engine's frames; its SPN is the signal's DBC attribute "SPN"
# (SPN 190 engine speed, 102 boost, ... and the proprietary SPNs of AIRPATH's high-resolution sensors).
sensor:
  stuck: {fmi: 2, lamp: amber, text: "sensor value stuck (erratic)"}
  out_of_range_high: {fmi: 0, lamp: amber, text: "sensor reading above its range"}
  out_of_range_low: {fmi: 1, lamp: amber, text: "sensor reading below its range"}
  stale: {fmi: 9, lamp: amber, text: "sensor frame not sent (abnormal update rate)"}
engine:
  soi_cmd_timeout: {spn: 516160, per_cylinder: true, fmi: 9, lamp: amber,
                    text: "no valid SOI_CMD for the cylinder's injection (held last valid SOI)"}
  base_map: {spn: 516170, per_cylinder: true, fmi: 31, lamp: amber,
             text: "cylinder on its base SOI map (SOI_CMD timed out)"}
  soi_cmd_e2e: {spn: 516180, fmi: 19, lamp: amber, hold_s: 2.0,
                text: "SOI_CMD rejected by its E2E check (CRC, counter)"}
  misfire: {spn: 1323, per_cylinder: true, fmi: 31, lamp: mil,
            text: "misfire: a fuelled cycle without combustion (SPN 1323..1328 cylinder 1..6 misfire)"}
controller:
  ca50_stale: {spn: 516190, per_cylinder: true, fmi: 9, lamp: amber,
               text: "no new CA50 of the cylinder (feedforward fallback)"}
  sensors_stale: {spn: 516200, fmi: 9, lamp: amber, text: "engine sensor frames stale (SOI held)"}
  combustion_e2e: {spn: 516210, per_cylinder: true, fmi: 19, lamp: amber, hold_s: 2.0,
                   text: "COMBUSTION rejected by its E2E check (CRC, counter)"}
