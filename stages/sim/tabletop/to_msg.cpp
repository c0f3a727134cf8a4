#include "to_msg.hpp"

#include "frame.hpp"

namespace sgflow::tabletop {

msg::RgbdFrame to_frame(const View& v, const std::vector<Object>& objects, int step, int view, int views, bool masks) {
  msg::RgbdFrame f;
  f.step = static_cast<std::uint32_t>(step);
  f.view = static_cast<std::uint32_t>(view);
  f.views = static_cast<std::uint32_t>(views);
  f.intrinsics = {static_cast<std::uint32_t>(v.camera.width), static_cast<std::uint32_t>(v.camera.height), v.camera.fx, v.camera.fy,
                  v.camera.cx, v.camera.cy};
  f.camera_in_base = vision::to_pose(v.camera.pose, "base", "camera_optical");
  f.rgb = v.image.rgb;
  f.depth = v.image.depth;
  if (masks) {
    f.instance_mask = v.image.mask;
    for (std::size_t i = 0; i < objects.size(); ++i) {
      f.instance_names.push_back(objects[i].name);
      f.instance_classes.push_back(objects[i].label);
      const world::InstanceBox& b = v.image.boxes[i];
      f.instance_pixels.push_back(b.pixels);
      f.instance_boxes.push_back(b.pixels == 0 ? msg::Box2{0, 0, 0, 0}
                                               : msg::Box2{static_cast<double>(b.x0), static_cast<double>(b.y0), static_cast<double>(b.x1 - b.x0 + 1),
                                                           static_cast<double>(b.y1 - b.y0 + 1)});
    }
  }
  return f;
}

msg::UnifiedSceneGraph to_truth(const TabletopWorld& w) {
  msg::UnifiedSceneGraph g;
  g.step = static_cast<std::uint32_t>(w.step());
  const auto& objects = w.objects();
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const Object& o = objects[i];
    msg::SceneNode n;
    n.name = o.name;
    n.id = static_cast<std::uint32_t>(i + 1);
    n.class_name = o.label;
    n.position = {o.position.x(), o.position.y(), o.position.z() + 0.5 * o.size.z()};
    if (o.info().shape == Shape::kMicrowave) n.attributes.push_back(o.door_open() ? "open" : "closed");
    g.nodes.push_back(std::move(n));
  }
  for (const auto& r : w.truth()) g.edges.push_back({r.subject, r.relation, r.object, 1.0});
  return g;
}

}  // namespace sgflow::tabletop
