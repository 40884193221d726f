cher_add_test(log_summary_test SOURCES log_summary_test.cc LIBS cher::inspect)
cher_add_test(csv_export_test SOURCES csv_export_test.cc LIBS cher::inspect)
cher_add_test(live_view_test SOURCES live_view_test.cc LIBS cher::inspect)
cher_add_test(action_stats_test SOURCES action_stats_test.cc journal_damage_test.cc LIBS cher::inspect)
